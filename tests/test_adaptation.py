"""experiment adaptation: random machines from the stated prior; one listed case's loop (quick)."""

from __future__ import annotations

import json

from _cli import run_cli

from spill_hls.sim import SpillConfig
from spill_hls.training.adaptation import MachinePrior


def test_the_prior_draws_machines_in_its_ranges_reproducibly() -> None:
    prior, base = MachinePrior(), SpillConfig()
    machines = [prior.draw(i) for i in range(40)]
    assert machines[3] == prior.draw(3) and machines[3] != machines[4]
    for m in machines:
        assert 1 <= m.latency <= 4 and abs(m.mains_freq - base.mains_freq) <= 0.5
        assert 0.7 * base.f_screen <= m.f_screen <= 1.3 * base.f_screen
        assert 0.6 <= m.ripple_amp <= 1.6 and len(m.extra_lines) <= 2
        assert all(20 <= f <= 400 for f in m.extra_lines)
    assert {len(m.extra_lines) for m in machines} == {0, 1, 2}
    assert {m.latency for m in machines} == {1, 2, 3, 4}


def test_quick_adaptation_runs_identifies_and_resumes(tmp_path, capsys) -> None:
    out = tmp_path / "exp"
    code, _, err = run_cli(
        capsys, "experiment", "adaptation", "--quick", "-o", out, "--eval-spills", "4", "--quiet"
    )
    assert code == 0, err
    doc = json.loads((out / "adaptation.json").read_text())
    (rec,) = doc["records"].values()
    first, second = rec["steps"]
    assert first["controller"] == "PID (safe start)" and second["identified"]["latency"] == 3
    assert set(rec["baselines"]) == {"pid", "nominal_observer", "adaptive_observer", "matched_observer"}
    assert "latency 3 cycles" in (out / "adaptation.md").read_text()
    cells = sorted((out / "cells").glob("*.json"))
    before = cells[0].read_text()
    code, _, err = run_cli(
        capsys, "experiment", "adaptation", "--quick", "-o", out, "--eval-spills", "4", "--quiet"
    )
    assert code == 0 and cells[0].read_text() == before  # the cell was reused, not recomputed


def test_the_pid_runs_on_until_the_latency_is_identified() -> None:
    """A latency posterior below `confident` keeps the PID, and its spill joins the next
    identification (here nothing is ever confident enough: posterior <= 1 < 1.01)."""
    from spill_hls.training.adaptation import AdaptationCell, machine_dict, run_machine

    cell = AdaptationCell(
        "unsure", machine_dict(SpillConfig(latency=3)), 901, schedule=(1, 2, 3), safe_spills=1, confident=1.01
    )
    rec = run_machine(cell, eval_spills=1)
    steps = rec["steps"]
    assert [s.get("deployed") for s in steps] == [None, False, False]
    assert [s.get("identified_from") for s in steps] == [None, 1, 2]
    assert all(s["sdf_mean"] == rec["baselines"]["pid"]["sdf_mean"] for s in steps)
    assert steps[2]["controller"].startswith("PID (latency")


def test_an_observer_that_fails_on_a_spill_is_withdrawn_and_its_latency_left_out() -> None:
    """Deployed at once (confident 0) and withdrawn after every spill it runs (a margin of -10):
    the PID runs the next spill, and the identification after it scans without that latency."""
    from spill_hls.training.adaptation import AdaptationCell, machine_dict, run_machine

    cell = AdaptationCell(
        "withdrawn", machine_dict(SpillConfig(latency=3)), 902, schedule=(1, 2, 3, 4), safe_spills=1,
        confident=0.0, revert_margin=-10.0,
    )  # fmt: skip
    rec = run_machine(cell, eval_spills=1)
    steps = rec["steps"]
    assert [s.get("deployed") for s in steps] == [None, True, False, True]
    assert rec["withdrawn_after_spills"] == [2, 4] and len(set(rec["withdrawn_latencies"])) == 2
    assert steps[1]["identified"]["latency"] != steps[3]["identified"]["latency"]
    assert steps[2]["controller"].startswith("PID (the observer for latency")
