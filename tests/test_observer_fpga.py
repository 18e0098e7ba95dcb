"""The harmonic observer on the FPGA (the `observer` op): convert, csim, emulator, verify.

Small configurations (80 cycles, 4 ripple lines, 3 mains hypotheses, latency 3) keep the csim
builds and loops short; the full-size figures are in bench/results/observer_fpga.md. The checks:
the emulator equals the csim bit for bit in the closed loop (the observer alone and under a
residual GRU), a mis-ordered float sum fails that check, the fixed-point controller follows the
float one, a tampered ir.json is refused in one line, and the op lives in its own files.
"""

from __future__ import annotations

import copy
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch
from _cli import one_error_line
from spill_hls._core import emulator as _emu

from spill_hls.artifact import save_model
from spill_hls.controllers.observer import HarmonicObserver, ObserverHypotheses, ObserverParams
from spill_hls.controllers.residual import ObserverResidual
from spill_hls.convert.api import convert
from spill_hls.errors import SpillHlsError
from spill_hls.estimate.estimate import estimate
from spill_hls.ir import IR, load_ir
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.verify.check import verify_project
from spill_hls.verify.csim import build_csim, compare, run_csim
from spill_hls.verify.emulator import EmulatedController, Emulator

needs_csim = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None, reason="cmake and g++ build the csim"
)

CONFIG = SpillConfig(cycles=80, harmonics=(60.0, 180.0, 300.0, 540.0), latency=3)
PARAMS = ObserverParams(bank=3, action_gain=0.9)  # a shrunk action: the gain is on both sides
SPILLS = 8


def _observer() -> HarmonicObserver:
    return HarmonicObserver(CONFIG, PARAMS)


def _residual() -> ObserverResidual:
    torch.manual_seed(0)
    c = ObserverResidual(_observer(), hidden=4, head_scale=1.0)
    with torch.no_grad():  # a residual that acts: tenths of an ampere
        c.head.weight.mul_(3.0)
    return c


@pytest.fixture(scope="module")
def projects(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("observer_fpga")
    out = {}
    for name, make in (("observer", _observer), ("residual", _residual)):
        save_model(root / f"{name}.pt", make())
        convert(root / f"{name}.pt", root / name)
        out[name] = root / name
    return out


@pytest.fixture(scope="module")
def loops(projects: dict[str, Path]) -> dict[str, EmulatedController]:
    """The emulator of each project in the closed loop on the observer's machine."""
    spills = SpillBatch.draw(evaluation_seeds(SPILLS), CONFIG)
    out = {}
    for name, p in projects.items():
        ctl = EmulatedController(load_ir(p))
        with torch.no_grad():
            run_loop(ctl, spills)
        out[name] = ctl
    return out


def test_the_frontend_emits_the_observer_op(projects: dict[str, Path]) -> None:
    ir = load_ir(projects["observer"])
    (op,) = ir.layers
    assert op.op == "observer" and op.inputs == ["e"] and ir.output.feedback == op.prev_action
    # 4 harmonics + 2 reserved extra-line slots (--max-extra-lines), a queue for latency <= 4
    assert (op.cycles, op.latency, op.lines, op.hypotheses, op.compartments) == (80, 3, 6, 3, 3)
    assert op.latency_max == 4
    assert all(np.float32(v) == v for v in op.ramp + op.tf + op.nu)
    res = load_ir(projects["residual"])
    assert [ly.op for ly in res.layers] == ["observer", "dense", "dense", "gru", "dense", "dense"]
    assert res.layers[-1].inputs == [res.layers[0].output, res.layers[-2].output]
    # the firmware carries the float kernel, compiled without fused multiply-adds
    assert (projects["observer"] / "firmware" / "spill_observer.h").is_file()
    assert "-ffp-contract=off" in (projects["observer"] / "CMakeLists.txt").read_text()


@needs_csim
@pytest.mark.parametrize("name", ["observer", "residual"])
def test_emulator_equals_csim_bit_for_bit(
    projects: dict[str, Path], loops: dict[str, EmulatedController], name: str
) -> None:
    ctl = loops[name]
    assert len(np.unique(ctl.raw)) > 100, "the controller must act, or equality proves little"
    acc = compare(ctl.raw, run_csim(build_csim(projects[name], build_type=""), ctl.inputs))
    assert acc.bit_exact, acc.summary()


@needs_csim
def test_a_misordered_float_sum_fails_the_check(
    projects: dict[str, Path], loops: dict[str, EmulatedController]
) -> None:
    """The mutation test: the emulator with one sum of the bank reversed (misround) parts from
    the csim, so the bit-exact check sees the order of float operations."""
    ctl = loops["observer"]
    em = Emulator(projects["observer"], SPILLS, misround=True)
    em.reset()
    raw = np.stack([em.step(ctl.inputs[:, k])[1] for k in range(ctl.inputs.shape[1])], 1)
    acc = compare(raw, run_csim(build_csim(projects["observer"], build_type=""), ctl.inputs))
    assert not acc.bit_exact and acc.mismatches > 0


@needs_csim
def test_the_vendor_headers_give_the_same_words(
    projects: dict[str, Path], loops: dict[str, EmulatedController], tmp_path: Path
) -> None:
    """The residual's csim against the vendor's ap_types (-DAP_TYPES_DIR) equals the emulator too:
    the float kernel and the fixed-point boundary casts do not depend on whose headers."""
    from spill_hls.vendor import vendor_ap_types_dir

    vendor = vendor_ap_types_dir(fetch=True)
    if vendor is None:
        pytest.skip("the vendor's ap_types headers cannot be fetched")
    build = tmp_path / "build_vendor"
    for cmd in (
        ["cmake", "-S", str(projects["residual"]), "-B", str(build), f"-DAP_TYPES_DIR={vendor}"],
        ["cmake", "--build", str(build), "--target", "csim"],
    ):
        subprocess.run(cmd, check=True, capture_output=True)
    ctl = loops["residual"]
    acc = compare(ctl.raw, run_csim(build / "csim", ctl.inputs))
    assert acc.bit_exact, acc.summary()


def test_the_fixed_point_observer_follows_the_float_one(projects: dict[str, Path]) -> None:
    r = verify_project(projects["observer"], spills=SPILLS, csim_spills=0, estimate=False)
    assert abs(float(r.sdf_loss.mean())) < 0.01, r.sdf_loss
    assert r.overflow_total == 0


@needs_csim
def test_verify_runs_on_the_observers_machine(projects: dict[str, Path]) -> None:
    r = verify_project(projects["residual"], spills=4, csim_spills=4)
    assert r.bit is not None and r.bit.bit_exact and not r.failures, r.failures
    assert r.sdf_float.shape == (4,) and r.estimate is not None
    assert r.estimate["uncalibrated"] == ["observer"]


def test_the_estimate_fits_the_tick_on_few_dsps(projects: dict[str, Path]) -> None:
    est = estimate(load_ir(projects["observer"]))
    row = next(ly for ly in est.layers if ly.op == "observer")
    assert row.multipliers == 4 and row.dsp == 20 and row.bram > 0
    assert est.fits_latency and est.uncalibrated == ["observer"]


def test_a_tampered_observer_ir_is_one_line(projects: dict[str, Path]) -> None:
    d0 = json.loads((projects["observer"] / "ir.json").read_text())
    for key, value, expect in (
        ("gate", 0.1, "not float32"),  # 0.1 is no float32 value
        ("ramp", [1.0], "ramp: 1 values"),
        ("lines", 99, "lines outside"),
    ):
        d = copy.deepcopy(d0)
        d["layers"][0][key] = value
        with pytest.raises(SpillHlsError) as e:
            IR.from_dict(d)
        assert expect in str(e.value) and "\n" not in str(e.value), str(e.value)
    older = copy.deepcopy(d0)  # an ir.json written before the action gain existed: no silent 1
    assert d0["layers"][0]["action_gain"] == 0.8999999761581421  # float32(0.9)
    del older["layers"][0]["action_gain"]
    with pytest.raises(SpillHlsError, match="layers\\[0\\]: missing field 'action_gain'"):
        IR.from_dict(older)
    p = load_ir(projects["observer"]).to_dict()  # the C++ reader, Python's validation bypassed
    p["layers"][0]["gate"] = 0.1
    with pytest.raises(ValueError, match="gate.*not a float32 value"):
        _emu.Emulator(p, 1)
    p = load_ir(projects["observer"]).to_dict()
    del p["layers"][0]["omega"]
    with pytest.raises(ValueError, match="missing field 'omega'"):
        _emu.Emulator(p, 1)


def test_convert_refuses_the_self_calibrating_observer(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    c = HarmonicObserver(CONFIG, PARAMS, hypotheses=ObserverHypotheses(latency=(0, 1)))
    save_model(tmp_path / "a.pt", c)
    msg = one_error_line(capsys, "convert", str(tmp_path / "a.pt"), "-o", str(tmp_path / "p"))
    assert "self-calibrating observer" in msg
    assert not (tmp_path / "p").exists()
