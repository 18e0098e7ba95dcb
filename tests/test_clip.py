"""The `clip` op end to end: a GRU controller that clamps its error (`error_clip`, kept in
model.pt) gets a `clip` layer from `convert`; the emulator equals the generated project's csim bit
for bit; ir.json without one of the op's fields is refused in one line naming it, by Python and by
the C++ reader; the estimator counts it (no multiplier); and the op lives in its own files."""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from _cli import one_error_line
from spill_hls._core import emulator as _emu

from spill_hls.artifact import load_model, save_model
from spill_hls.controllers import GRUController
from spill_hls.convert.api import convert
from spill_hls.convert.precision import config_from_dict
from spill_hls.errors import SpillHlsError
from spill_hls.estimate.estimate import estimate
from spill_hls.ir import IR, load_ir
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.verify.csim import build_csim, compare, run_csim
from spill_hls.verify.emulator import EmulatedController

needs_csim = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None, reason="cmake and g++ build the csim"
)

SPILLS = 20
LO, HI = -0.05, 0.04
#: the clip's result narrower than its input (ap_fixed<18,8> by default): Y(x) rounds
NARROW = {"LayerName": {"error_clip": {"Precision": {"activation": "ap_fixed<9,2,AP_RND,AP_SAT>"}}}}


def _model(seed: int) -> GRUController:
    torch.manual_seed(seed)
    c = GRUController(6, clip=10.0, error_clip=(LO, HI))
    with torch.no_grad():  # an active controller: actions of several amperes, gates off centre
        c.embed_error.weight.mul_(300.0)
        c.head.weight.mul_(8.0)
    return c


MODELS = {"clip": (0, None), "clip_narrow": (1, NARROW)}


@pytest.fixture(scope="module")
def projects(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("clip")
    out = {}
    for name, (seed, cfg) in MODELS.items():
        save_model(root / f"{name}.pt", _model(seed))
        convert(root / f"{name}.pt", root / name, config_from_dict(cfg))
        out[name] = root / name
    return out


def test_the_frontend_emits_the_clip_first(projects: dict[str, Path]) -> None:
    ir = load_ir(projects["clip"])
    assert [ly.op for ly in ir.layers] == ["clip", "dense", "dense", "gru", "dense"]
    clip = ir.layers[0]
    assert clip.name == "error_clip" and clip.inputs == ["e"] and ir.layers[1].inputs == [clip.output]
    assert clip.products() == 0 and clip.multipliers() == 0
    assert clip.bounds.source == [LO, HI] and ir.tensor(clip.output).precision == ir.input_precision
    narrow = load_ir(projects["clip_narrow"]).layers[0]
    assert str(narrow.bounds.precision) == "ap_fixed<9,2,AP_RND,AP_SAT>"


@needs_csim
@pytest.mark.parametrize("name", list(MODELS))
def test_emulator_equals_csim_bit_for_bit(projects: dict[str, Path], name: str) -> None:
    spills = SpillBatch.draw(evaluation_seeds(SPILLS))
    ctl = EmulatedController(load_ir(projects[name]))
    with torch.no_grad():
        run_loop(ctl, spills)
    e = ctl.inputs - 1.0
    assert (e > HI).sum() > 100 and (e < LO).sum() > 100, "both bounds must clamp, or equality proves little"
    assert len(np.unique(ctl.raw)) > 20, "the controller must act"
    acc = compare(ctl.raw, run_csim(build_csim(projects[name], build_type=""), ctl.inputs))
    assert acc.bit_exact, acc.summary()


def test_a_missing_clip_field_is_one_line(projects: dict[str, Path]) -> None:
    d0 = json.loads((projects["clip"] / "ir.json").read_text())
    assert d0["layers"][0]["op"] == "clip"
    for k in d0["layers"][0]:
        if k == "op":  # the dispatch: "unknown op"
            continue
        d = copy.deepcopy(d0)
        del d["layers"][0][k]
        with pytest.raises(SpillHlsError) as e:
            IR.from_dict(d)
        msg = str(e.value)
        assert msg.startswith("IR") and "\n" not in msg and f"layers[0]: missing field '{k}'" in msg, msg
        if k == "reuse_factor":  # pragmas and the estimate only: the emulator never reads it
            continue
        # the C++ reader, Python's validation bypassed
        p = load_ir(projects["clip"]).to_dict()
        del p["layers"][0][k]
        with pytest.raises(ValueError) as ce:
            _emu.Emulator(p, 2)
        assert "\n" not in str(ce.value) and f"missing field '{k}'" in str(ce.value), str(ce.value)


def test_bounds_must_be_ordered_and_in_the_result_precision(projects: dict[str, Path]) -> None:
    d0 = json.loads((projects["clip"] / "ir.json").read_text())
    d = copy.deepcopy(d0)
    d["layers"][0]["bounds"]["raw"].reverse()
    with pytest.raises(SpillHlsError, match="error_clip: bounds lo > hi"):
        IR.from_dict(d)
    d = copy.deepcopy(d0)
    d["layers"][0]["bounds"]["precision"] = "ap_fixed<20,8>"
    with pytest.raises(SpillHlsError, match="error_clip: bounds precision"):
        IR.from_dict(d)


def test_the_estimator_counts_the_clip(projects: dict[str, Path]) -> None:
    est = estimate(load_ir(projects["clip"]))
    row = next(ly for ly in est.layers if ly.name == "error_clip")
    assert row.op == "clip" and row.multipliers == 0 and row.dsp == 0 and row.lut > 0 and row.cycles >= 1


def test_error_clip_is_kept_in_model_pt_and_clamps(tmp_path: Path) -> None:
    c = _model(0)
    save_model(tmp_path / "m.pt", c)
    back = load_model(tmp_path / "m.pt")
    assert isinstance(back, GRUController) and back.error_clip == (LO, HI)
    assert back.hyperparameters() == {"hidden": 6, "error_clip": [LO, HI]}
    assert torch.equal(back.clamp_error(torch.tensor([-1.0, 0.0, 1.0])), torch.tensor([LO, 0.0, HI]))
    assert GRUController(4).hyperparameters() == {"hidden": 4}  # older models load unchanged
    with pytest.raises(ValueError, match="lo < hi"):
        GRUController(4, error_clip=(0.1, -0.1))


def test_train_refuses_a_bad_error_clip(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    for argv, text in (
        (["train", "gru", "--error-clip", "0.5"], "--error-clip must be LO,HI"),
        (["train", "gru", "--error-clip", "1,-1"], "LO < HI"),
        (["train", "tcn", "--error-clip=-1,1"], "--error-clip is for gru"),
    ):
        assert text in one_error_line(capsys, *argv, "-o", str(tmp_path / "x.pt"))
    assert not (tmp_path / "x.pt").exists()
