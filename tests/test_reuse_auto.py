"""`--reuse-factor auto`, the default: per layer, the fewest DSPs whose estimated latency meets the
target (10 % of the tick unless --latency-target-us says otherwise); an explicit number wins."""

from __future__ import annotations

from pathlib import Path

import pytest
from _cli import one_error_line, run_cli

from spill_hls.artifact import load_model
from spill_hls.convert.frontend import build_ir
from spill_hls.convert.precision import HLSConfig, config_from_dict
from spill_hls.convert.reuse import candidates
from spill_hls.estimate.estimate import estimate


def _est(model: str, cfg: HLSConfig):  # noqa: ANN202 - an Estimate and its IR
    ir = build_ir(load_model(model), cfg, "m")
    return ir, estimate(ir)


def test_default_gru16_takes_a_tenth_of_the_dsps_within_the_target() -> None:
    _, today = _est("builtin:gru16", config_from_dict({"Model": {"ReuseFactor": 1}}))
    ir, auto = _est("builtin:gru16", HLSConfig())
    assert auto.dsp <= 0.1 * today.dsp, (auto.dsp, today.dsp)
    assert auto.latency_us <= 10.0 and ir.source["reuse"]["latency_target_us"] == 10.0
    assert ir.source["reuse"]["dsp"] == auto.dsp and set(ir.source["reuse"]["factors"]) == {
        ly.name for ly in ir.layers
    }


def test_a_tighter_target_buys_speed_with_dsps() -> None:
    _, loose = _est("builtin:gru16", HLSConfig())
    _, tight = _est("builtin:gru16", config_from_dict({"Model": {"LatencyTargetUs": 1}}))
    assert tight.latency_us <= 1.0 < loose.latency_us and tight.dsp > loose.dsp


def test_an_explicit_factor_wins() -> None:
    ir, _ = _est("builtin:gru16", config_from_dict({"LayerName": {"cell": {"ReuseFactor": 4}}}))
    layers = {ly.name: ly.reuse_factor for ly in ir.layers}
    assert layers["cell"] == 4 and layers["head"] > 1 and "cell" not in ir.source["reuse"]["factors"]
    ir, _ = _est("builtin:gru16", config_from_dict({"Model": {"ReuseFactor": 2}}))
    assert {ly.reuse_factor for ly in ir.layers} == {2} and "reuse" not in ir.source


def test_the_observer_keeps_its_lanes_and_the_gru_gets_the_target_on_top() -> None:
    ir, est = _est("builtin:observer-gru16", HLSConfig())
    assert ir.layers[0].op == "observer" and ir.layers[0].multipliers() == 4
    target = ir.source["reuse"]["latency_target_us"]
    assert 10.0 < target <= 100.0 and est.latency_us <= target and est.fits_latency


def test_candidates_end_at_one_multiplier() -> None:
    assert candidates(1) == [1] and candidates(3) == [1, 2, 3] and candidates(16) == [1, 2, 4, 8, 16]
    assert candidates(2304)[-2:] == [2048, 2304]


def test_cli_prints_the_choice_and_refuses_bad_values(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, out, _ = run_cli(capsys, "convert", "builtin:gru16", "-o", str(tmp_path / "p"))
    assert code == 0 and "reuse auto: " in out and "10 us target" in out
    code, out, _ = run_cli(
        capsys, "convert", "builtin:gru16", "-o", str(tmp_path / "q"), "--reuse-factor", "auto"
    )
    assert code == 0 and "reuse auto: " in out
    for argv, text in (
        (["--reuse-factor", "0"], "--reuse-factor"),
        (["--reuse-factor", "fast"], "--reuse-factor"),
        (["--latency-target-us", "-1"], "--latency-target-us"),
    ):
        line = one_error_line(capsys, "convert", "builtin:gru16", "-o", str(tmp_path / "r"), *argv)
        assert text in line
    assert not (tmp_path / "r").exists()
    yaml = tmp_path / "c.yaml"
    yaml.write_text("Model:\n  ReuseFactor: sometimes\n")
    line = one_error_line(
        capsys, "convert", "builtin:gru16", "-o", str(tmp_path / "r"), "--config", str(yaml)
    )
    assert "Model.ReuseFactor" in line and "auto" in line


def test_an_unreachable_target_keeps_the_fastest_design_and_says_so(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    argv = ["convert", "builtin:gru16", "-o", str(tmp_path / "p"), "--latency-target-us", "0.05"]
    code, out, _ = run_cli(capsys, *argv)
    assert code == 0 and "the fastest design; the 0.05 us target is not met" in out
    ir, _ = _est("builtin:gru16", config_from_dict({"Model": {"LatencyTargetUs": 0.05}}))
    assert {ly.reuse_factor for ly in ir.layers} == {1}
