"""Calibration of the default model on the 1000-spill evaluation set (SPILL_MODEL.md section 6).

The PID gains are the best of the grid search recorded in bench/results/sim_calibration.md
(bench/calibrate_pid.py); this test checks that they still give the paper's PID+GS level. The
reference spills' statistics come from tests/data/reference_stats.json (the files themselves are
third-party and not in the repository); where the files are present, the record is re-measured.
"""

from __future__ import annotations

import pytest
import torch
from _reference import recorded, reference_dir_or_skip

from spill_hls.controllers import PIDController
from spill_hls.controllers.baselines import OpenLoop, Oracle
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig, summarize
from spill_hls.sim.reference import reference_stats, spill_stats
from spill_hls.sim.sets import evaluation_seeds

#: Best grid-searched gains (Gp, Gi, Gd) on training spills 0..99, see bench/results/.
BEST_PID = (0.0, 0.3, 0.0)


@pytest.fixture(scope="module")
def evaluation():
    spills = SpillBatch.draw(evaluation_seeds(), SpillConfig())
    with torch.no_grad():
        return spills, run_loop(OpenLoop(), spills)


def test_disturbance_free_spill_is_flat():
    spills = SpillBatch.draw(evaluation_seeds(2), SpillConfig().disturbance_free())
    with torch.no_grad():
        assert float(run_loop(OpenLoop(), spills).sdf.min()) > 0.99


def test_open_loop_level_and_spread(evaluation):
    _, ol = evaluation
    mean, _ = summarize(ol.sdf)
    assert 0.45 <= mean <= 0.60
    assert float((ol.sdf < 0.4).float().mean()) > 0.02
    assert float((ol.sdf > 0.7).float().mean()) > 0.02


def test_oracle_is_the_ceiling(evaluation):
    spills, ol = evaluation
    with torch.no_grad():
        orc = run_loop(Oracle(), spills)
    assert summarize(orc.sdf)[0] > 0.9


def test_grid_searched_pid_matches_the_paper(evaluation):
    spills, ol = evaluation
    with torch.no_grad():
        pid = run_loop(PIDController(*BEST_PID), spills)
    assert 0.65 <= summarize(pid.sdf)[0] <= 0.71


def test_gaps_and_bursts_near_the_reference(evaluation):
    _, ol = evaluation
    st = spill_stats(ol.intensity.double().numpy())
    ref = recorded()["stats"]
    assert abs(float(st["below_0.1"].mean()) - ref["Normal.txt"]["below_0.1"]) < 0.03
    assert 0.05 < float(st["above_2"].mean()) < 0.2
    # The reference's SDF lies inside the model's spread of spills.
    for name in ("Normal.txt", "Pathological.txt"):
        assert float(st["sdf"].min()) < ref[name]["sdf"] < float(st["sdf"].max())


def test_recorded_reference_stats_match_the_files():
    """The record the calibration relies on is what the files measure (skipped without them)."""
    measured = reference_stats(reference_dir_or_skip())
    rec = recorded()["stats"]
    assert set(measured) == set(rec)
    for name, stats in measured.items():
        assert stats == pytest.approx(rec[name], rel=1e-9, abs=1e-12), name
