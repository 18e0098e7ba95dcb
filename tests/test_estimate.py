"""The latency and resource estimator: the public anchor within stated bounds, monotonic in reuse
factor and precision, narrow products on LUTs, the tick budget, and refusals of unknown parts."""

from __future__ import annotations

import json

import pytest
import torch
from _cli import one_error_line
from anchor import ANCHOR, gru_layer_ir  # bench/anchor.py

from spill_hls.controllers import GRUController, PIDController, TCNController
from spill_hls.convert.frontend import build_ir
from spill_hls.convert.precision import config_from_dict
from spill_hls.errors import SpillHlsError
from spill_hls.estimate.csd import classify, csd_digits
from spill_hls.estimate.estimate import estimate, estimate_to_dict, format_estimate
from spill_hls.estimate.primitives import dsp_tiles, mult_cost
from spill_hls.targets.parts import ARRIA10, SERIES7, ULTRASCALE_PLUS, lookup_part

#: Error bounds against the anchor (bench/results/estimate.md has the achieved figures).
BOUNDS = {"dsp": 0.15, "latency_cycles": 0.10, "ff": 0.15, "lut": 0.15}


def _err(est: float, ref: float) -> float:
    return (est - ref) / ref


def _ir(kind: str, **model):
    torch.manual_seed(0)
    c = {
        "gru": lambda: GRUController(8),
        "tcn": lambda: TCNController(4, 3, (1, 2, 4)),
        "pid": lambda: PIDController(2.0, 0.5, 0.1),
    }[kind]()
    cfg = config_from_dict({"Model": model} if model else None)
    return build_ir(c, cfg, kind)


def test_anchor_within_bounds():
    est = estimate(gru_layer_ir())
    cell = est.layers[0]
    got = {"dsp": cell.dsp, "latency_cycles": cell.cycles, "ff": cell.ff, "lut": cell.lut}
    for k, bound in BOUNDS.items():
        assert abs(_err(got[k], ANCHOR[k])) <= bound, (k, got[k], ANCHOR[k])
    # 2 x 192 shared MAC multipliers (12288 products each / 64) + 2H gate products, all on DSP48E2
    assert cell.multipliers == 2 * 192 + 2 * 64
    # the tables are the only block RAMs: a dual-port copy per two lookups (3H lookups)
    assert cell.bram == (2 * 64 + 64) // 2


def test_reuse_factor_trades_dsps_for_cycles():
    prev = None
    for rf in (1, 2, 8, 32):
        e = estimate(_ir("gru", ReuseFactor=rf))
        if prev is not None:
            assert e.dsp < prev.dsp and e.latency_cycles > prev.latency_cycles
        prev = e
    tcn1, tcn4 = estimate(_ir("tcn", ReuseFactor=1)), estimate(_ir("tcn", ReuseFactor=4))
    assert tcn4.dsp < tcn1.dsp and tcn4.latency_cycles > tcn1.latency_cycles


@pytest.mark.parametrize("kind", ["gru", "tcn", "pid"])
def test_wider_precision_never_costs_less(kind):
    prev = None
    for w in (10, 14, 18, 24, 32):
        e = estimate(_ir(kind, Precision=f"ap_fixed<{w},6>", ReuseFactor=2))
        if prev is not None:
            for k in ("dsp", "lut", "ff", "bram"):
                assert getattr(e, k) >= getattr(prev, k), (kind, w, k)
        prev = e


def test_narrow_products_go_to_luts():
    assert mult_cost(8, 16, ULTRASCALE_PLUS)[0] == 0 and mult_cost(8, 16, ULTRASCALE_PLUS)[1] > 0
    assert mult_cost(9, 16, ULTRASCALE_PLUS) == (1.0, 0)
    narrow = gru_layer_ir(precision="ap_fixed<8,4>", accum="ap_fixed<16,8>", table="ap_fixed<8,2>")
    wide = gru_layer_ir()
    en, ew = estimate(narrow), estimate(wide)
    assert en.dsp == 0 and en.lut > 0
    assert ew.dsp > 0


def test_dsp_cascades_follow_operand_widths():
    assert dsp_tiles(27, 18, ULTRASCALE_PLUS) == 1
    assert dsp_tiles(18, 27, ULTRASCALE_PLUS) == 1
    assert dsp_tiles(28, 18, ULTRASCALE_PLUS) == 2
    assert dsp_tiles(32, 32, ULTRASCALE_PLUS) == 4
    assert dsp_tiles(26, 18, SERIES7) == 2  # DSP48E1 is 25x18
    # Arria 10: two 18x19 per block, one 27x27, wider ones tile 27x27
    assert mult_cost(18, 19, ARRIA10) == (0.5, 0)
    assert mult_cost(27, 27, ARRIA10) == (1.0, 0)
    assert mult_cost(28, 27, ARRIA10) == (2.0, 0)


def test_budget_flags_an_over_budget_design():
    big = gru_layer_ir(n_in=256, hidden=256, reuse_factor=3 * 256 * 256, clock_period_ns=10.0)
    e = estimate(big)
    assert not e.fits_latency and not e.fits and e.latency_us > e.budget_us == 100.0
    assert "OVER BUDGET" in format_estimate(e)
    small = estimate(_ir("pid"))
    assert small.fits and small.latency_us < 1.0


def test_too_many_dsps_do_not_fit_a_small_part():
    e = estimate(_ir("gru", ReuseFactor=1), part="xc7z020clg400-1")  # real weights: most need a DSP
    assert e.fits_latency and not e.fits_resources and e.share["dsp"] > 1.0
    assert "Does not fit" in format_estimate(e)


def test_unknown_part_refused_in_one_line():
    with pytest.raises(SpillHlsError) as ei:
        estimate(_ir("pid"), part="xc9nonexistent")
    msg = str(ei.value)
    assert "unknown part" in msg and "\n" not in msg
    assert lookup_part("XCU50-FSVH2104-2-E").name == "xcu50-fsvh2104-2-e"
    assert lookup_part("xcu250-figd2104-2L-e").dsp == 12_288


def test_intel_part_counts_m20k_and_half_blocks():
    e = estimate(gru_layer_ir(), part="10AX115S2F45I1SG")
    x = estimate(gru_layer_ir())
    assert e.units == {"dsp": "DSP block", "lut": "ALM", "bram": "M20K"}
    assert e.dsp < x.dsp  # 16x16 products pair up in 18x19 halves
    assert e.bram18k is None and x.bram18k == x.bram


def test_dict_and_markdown():
    e = estimate(_ir("gru"))
    d = json.loads(json.dumps(estimate_to_dict(e)))
    for k in (
        "latency_cycles",
        "latency_us",
        "budget_us",
        "dsp",
        "lut",
        "ff",
        "bram",
        "lutram",
        "fits",
        "share",
    ):
        assert k in d
    assert [ly["name"] for ly in d["layers"]][:4] == ["embed_error", "embed_action", "cell", "head"]
    md = format_estimate(e)
    assert "| cell | gru |" in md and "**total**" in md and "DSP48E2" in md


def test_clock_changes_time_not_cycles_at_equal_schedule():
    ir = _ir("gru", ReuseFactor=4)
    slow = estimate(ir, clock_period_ns=10.0)
    fast = estimate(ir, clock_period_ns=5.0)
    assert slow.latency_cycles <= fast.latency_cycles  # more logic chains into a longer cycle
    assert slow.latency_us > fast.latency_us * 1.2
    assert slow.dsp == fast.dsp


# ----- separate reuse factors for the GRU's W_ih and W_hh (issue 15)
def test_gru_takes_a_reuse_factor_per_matrix():
    ir = _ir("gru")  # H = 8: W_ih 24 x 16, W_hh 24 x 8
    cfg = config_from_dict({"LayerName": {"cell": {"ReuseFactor": 4, "RecurrentReuseFactor": 8}}})
    torch.manual_seed(0)
    ir = build_ir(GRUController(8), cfg, "gru")
    cell = next(ly for ly in ir.layers if ly.op == "gru")
    assert (cell.reuse_factor, cell.reuse_hh, cell.interval()) == (4, 8, 8)
    assert (cell.multipliers_ih(), cell.multipliers_hh()) == (24 * 16 // 4, 24 * 8 // 8)
    notes = " ".join(next(ly for ly in estimate(ir).layers if ly.op == "gru").notes)
    assert "384 products on 96 multipliers x 4 cycles" in notes
    assert "192 products on 24 multipliers x 8" in notes
    same = build_ir(GRUController(8), config_from_dict({"Model": {"ReuseFactor": 4}}), "gru")
    assert next(ly for ly in same.layers if ly.op == "gru").recurrent_reuse_factor is None
    model_level = config_from_dict({"Model": {"ReuseFactor": 2, "RecurrentReuseFactor": 16}})
    assert model_level.recurrent_reuse_for("cell") == 16 and model_level.reuse_for("cell") == 2


def test_recurrent_reuse_factor_refused_where_it_means_nothing(capsys, tmp_path):
    with pytest.raises(SpillHlsError, match="only a gru layer has a recurrent matrix"):
        config_from_dict({"LayerName": {"head": {"RecurrentReuseFactor": 2}}}).check_layers({"head": "dense"})
    with pytest.raises(SpillHlsError, match="RecurrentReuseFactor"):
        config_from_dict({"LayerName": {"cell": {"RecurrentReuseFactor": 0}}})
    line = one_error_line(
        capsys, "convert", "builtin:gru16", "-o", tmp_path / "p", "--recurrent-reuse-factor", "-3"
    )
    assert "--recurrent-reuse-factor" in line


# ----- value-aware constant multiplication at reuse factor 1 (issue 15)
def test_csd_digits_and_the_dsp_rule():
    values = (0, 1, 2, 3, 5, 7, 11, 15, 23, -7, 85)
    assert [csd_digits(v) for v in values] == [0, 1, 1, 2, 2, 2, 3, 2, 3, 2, 4]
    for v in range(-5000, 5000):  # CSD: no two adjacent non-zero digits, never more digits than binary
        assert csd_digits(v) <= bin(abs(v)).count("1")
    cp = classify([0, 1, 3, 11, 0, 0, 23, 85], 2, 4)
    assert (cp.zeros, cp.shifts, cp.shift_adds, cp.dsp, cp.terms_per_row) == (3, 1, 1, 3, (3, 2))


def test_reuse_factor_1_costs_constants_by_value():
    ir = _ir("gru", ReuseFactor=1)
    e = estimate(ir)
    cell = next(ly for ly in ir.layers if ly.op == "gru")
    expected = sum(csd_digits(r) >= 3 for r in cell.w_ih.raw + cell.w_hh.raw)
    est_cell = next(ly for ly in e.layers if ly.op == "gru")
    assert est_cell.multipliers == expected + 2 * 8  # + the 2H gate products
    assert est_cell.lutram == 0  # constants: no ROM
    zero = estimate(gru_layer_ir(reuse_factor=1))  # all-zero weights: no matrix products at all
    assert zero.layers[0].multipliers == 2 * 64


def test_every_figure_is_called_an_estimate_with_its_measured_error():
    from spill_hls.estimate.bands import ERROR_BANDS

    e = estimate(_ir("gru"))
    md = format_estimate(e)
    assert "Latency (estimate)" in md and "estimate, no vendor tool" in md
    row = next(ln for ln in md.splitlines() if ln.startswith("| error, median / worst"))
    m, w, _ = ERROR_BANDS["lut"]
    assert f"{100 * m:.0f} % / {100 * w:.0f} %" in row
    d = estimate_to_dict(e)
    assert d["error_bands"]["dsp"] == {
        "median": ERROR_BANDS["dsp"][0],
        "worst": ERROR_BANDS["dsp"][1],
        "reports": ERROR_BANDS["dsp"][2],
    }


def test_recurrent_reuse_factor_for_a_model_without_a_gru_is_refused(capsys, tmp_path):
    line = one_error_line(
        capsys, "convert", "builtin:pid", "-o", tmp_path / "p", "--recurrent-reuse-factor", "4"
    )
    assert "no gru layer" in line


def test_generated_gru_pragmas_follow_each_matrix_reuse_factor(tmp_path):
    """The project's GRU config: W_ih partitioned by ReuseFactor, W_hh by RecurrentReuseFactor, and the
    pipelined kernel's interval the larger of the two (kernels.h `gru` pragmas)."""
    from spill_hls.cli import main

    p = tmp_path / "p"
    assert (
        main(
            ["convert", "builtin:gru16", "-o", str(p), "--reuse-factor", "4", "--recurrent-reuse-factor", "8"]
        )
        == 0
    )
    text = (p / "firmware" / "parameters.h").read_text()
    cell = text[text.index("struct cell_cfg") :].split("};", 1)[0]
    assert "reuse_factor = 8;" in cell  # the interval: max(4, 8)
    assert "multipliers_ih = 384;" in cell and "multipliers_hh = 96;" in cell  # 1536 / 4, 768 / 8
    readme = (p / "README.md").read_text()
    assert "| cell | gru |" in readme and "| 4 (W_ih) / 8 (W_hh) |" in readme  # both, not W_ih's alone
