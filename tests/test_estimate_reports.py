"""The estimator against public synthesis reports (issue 15): hls4ml GRU cells and dense layers whose
Vivado/Vitis HLS figures and sources are in tests/data/synthesis_reports.json, estimated in the
hls4ml-layout mode. Bounds (the issue's acceptance): median |error| <= 10 % and worst <= 25 % for
DSP and cycles, median <= 30 % for LUT and FF, on the GRU cells and on the dense layers.
bench/bench_estimate.py prints the table and the achieved figures (bench/results/estimate.md)."""

from __future__ import annotations

import json
import statistics

import pytest
from anchor import REPORTS, published, report_estimate, report_ir, report_rows  # bench/anchor.py

from spill_hls.errors import SpillHlsError
from spill_hls.estimate.csd import dsp_weights
from spill_hls.estimate.estimate import estimate

BOUNDS = {"dsp": (0.10, 0.25), "cycles": (0.10, 0.25), "lut": (0.30, None), "ff": (0.30, None)}


def _errors(kind: str) -> dict[str, list[float]]:
    errs: dict[str, list[float]] = {k: [] for k in BOUNDS}
    for row in report_rows():
        if row["kind"] != kind:
            continue
        est, pub = report_estimate(row), published(row)
        for k in BOUNDS:
            if row["whole_model"] and k != "dsp":  # the CI rows are whole models (with an ELU table)
                continue
            errs[k].append(abs(est[k] / pub[k] - 1.0))
    return errs


def test_fixture_rows_carry_their_sources():
    rows = json.loads(REPORTS.read_text())["rows"]
    assert sum(r["kind"] == "gru" for r in rows) == 9 and sum(r["kind"] == "dense" for r in rows) == 13
    for r in rows:
        src = r["source"]
        assert src["repo"] and len(src["commit"]) == 40 and src["path"].endswith((".rpt", ".json")), r["id"]
        assert r["published"]["dsp"] >= 1 and r["published"]["cycles_min"] <= r["published"]["cycles_max"]
        if r["reuse_factor"] == 1 and r["weights"]:
            n_in, n_out = r["n_in"], (3 * r["hidden"] if r["kind"] == "gru" else r["n_out"])
            assert len(r["weights"].get("w_ih", r["weights"].get("w"))) == n_in * n_out


@pytest.mark.parametrize("kind", ["gru", "dense"])
def test_hls4ml_layout_within_the_issue_bounds(kind):
    errs = _errors(kind)
    for k, (median_bound, worst_bound) in BOUNDS.items():
        median, worst = statistics.median(errs[k]), max(errs[k])
        assert median <= median_bound, (kind, k, f"median {median:.1%}")
        if worst_bound is not None:
            assert worst <= worst_bound, (kind, k, f"worst {worst:.1%}")


def test_csd_rule_matches_the_published_reuse_1_matrices():
    """A DSP per weight with >= 3 CSD digits: each of the fixture's ten published reuse-1 matrices
    (D3, D4, D5, D11 and the GRU cells' W_ih and W_hh modules of G2, G3, G4) within 4 %."""
    checked = 0
    for row in report_rows():
        if row["reuse_factor"] != 1 or not row["weights"]:
            continue
        pub = (
            {"w": row["published"]["dsp"]}
            if row["kind"] == "dense"
            else {k: v["dsp"] for k, v in row["published_matrices"].items()}
        )
        for k, dsp in pub.items():
            got = dsp_weights(row["weights"][k])
            assert abs(got / dsp - 1) <= 0.04, (row["id"], k, got, dsp)
            checked += 1
    assert checked == 10


def test_recurrent_reuse_factor_is_what_the_largest_misses_needed():
    """G8 (W_ih RF 288, W_hh RF 3072): one RF for both matrices gives a tenth of the published cycles."""
    g8 = next(r for r in report_rows() if r["id"] == "G8")
    both = dict(g8, recurrent_reuse_factor=None)
    pub = published(g8)["cycles"]
    assert abs(report_estimate(g8)["cycles"] / pub - 1) < 0.05
    assert report_estimate(both)["cycles"] < 0.2 * pub


def test_hls4ml_layout_refuses_what_it_has_no_kernel_for():
    ir = report_ir(next(r for r in report_rows() if r["id"] == "D1"))
    with pytest.raises(SpillHlsError, match="strategy must be one of"):
        estimate(ir, layout="hls4ml", strategy="Fast")
    with pytest.raises(SpillHlsError, match="layout must be one of"):
        estimate(ir, layout="vivado")


def test_error_bands_verify_prints_are_the_fixtures():
    """estimate/bands.py (what verify prints next to each figure) equals the fixture's pooled errors."""
    from bench_estimate import report_errors  # bench/bench_estimate.py

    from spill_hls.estimate.bands import ERROR_BANDS

    errs = report_errors()["all"]
    for k, key in (("cycles", "cycles"), ("dsp", "dsp"), ("lut", "lut"), ("ff", "ff"), ("bram18k", "bram")):
        got = (round(statistics.median(errs[k]), 2), round(max(errs[k]), 2), len(errs[k]))
        assert got == ERROR_BANDS[key], (key, got, ERROR_BANDS[key])
