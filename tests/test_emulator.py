"""The emulator against the csim of generated projects, raw words, in the closed loop: GRU (exact
accumulators, fast path; and a narrow wrapping configuration, slow path with overflows), TCN and
PID on 20 evaluation spills x 430 steps. A mis-rounded emulator must fail the same check."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from spill_hls.artifact import save_model
from spill_hls.controllers import GRUController, PIDController, TCNController
from spill_hls.convert.api import convert
from spill_hls.convert.precision import config_from_dict
from spill_hls.ir import load_ir
from spill_hls.ir.precision import Precision
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch
from spill_hls.sim.gaps import stress_spills
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.verify.csim import build_csim, compare, run_csim
from spill_hls.verify.emulator import EmulatedController, Emulator

pytestmark = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None, reason="cmake and g++ build the csim"
)

SPILLS = 20
NARROW = {
    "Model": {
        "Precision": {
            "default": "ap_fixed<12,4,AP_TRN,AP_WRAP>",
            "accum": "ap_fixed<14,4,AP_RND,AP_WRAP>",
            "output": "ap_fixed<14,6,AP_RND_CONV,AP_SAT>",
        },
        "Tables": {"sigmoid": {"Size": 64, "Indexing": "centre"}, "tanh": {"Size": 32}},
    }
}


def _gru(hidden: int, seed: int) -> GRUController:
    torch.manual_seed(seed)
    c = GRUController(hidden, clip=10.0)
    with torch.no_grad():  # an active controller: actions of several amperes, gates off centre
        c.embed_error.weight.mul_(30.0)
        c.head.weight.mul_(8.0)
    return c


def _tcn() -> TCNController:
    torch.manual_seed(2)
    c = TCNController(4, 3, (1, 2, 4, 8, 14), clip=20.0)
    with torch.no_grad():  # unit gain per layer, live ReLUs
        for i, conv in enumerate(c.convs):
            conv.weight.normal_()
            conv.weight.mul_((40.0 if i == 0 else 1.0) / conv.weight.abs().sum((1, 2)).max())
            conv.bias.uniform_(0.0, 0.5)
        c.head.weight.normal_()
        c.head.bias.zero_()
    return c


WIDE = {"Model": {"Precision": "ap_fixed<32,10,AP_RND,AP_SAT>"}}


def _tcn_feedback() -> TCNController:
    """A TCN whose first layer also reads its previous action: recurrent through the action."""
    torch.manual_seed(3)
    c = TCNController(4, 3, (1, 2, 4), clip=20.0, feedback=True)
    with torch.no_grad():
        for i, conv in enumerate(c.convs):
            conv.weight.normal_()
            conv.weight.mul_((40.0 if i == 0 else 1.0) / conv.weight.abs().sum((1, 2)).max())
            conv.bias.uniform_(0.0, 0.5)
        c.convs[0].weight[:, 1].mul_(0.05)  # a loop gain below 1 through the action
        c.head.weight.normal_()
        c.head.bias.zero_()
    return c


MODELS = {
    "gru": (lambda: _gru(8, 0), None),
    "tcn_feedback": (_tcn_feedback, WIDE),  # wide: no saturation, so it can follow the float model
    "gru_narrow": (lambda: _gru(6, 1), NARROW),
    "tcn": (_tcn, None),
    "pid": (lambda: PIDController(4.0, 0.8, 2.0, clip=3.0, integral_limit=2.0), None),
}


@pytest.fixture(scope="module")
def projects(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("emu")
    out = {}
    for name, (make, cfg) in MODELS.items():
        save_model(root / f"{name}.pt", make())
        convert(root / f"{name}.pt", root / name, config_from_dict(cfg) if cfg else None)
        out[name] = root / name
    return out


@pytest.fixture(scope="module")
def loops(projects: dict[str, Path]) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, dict]]:
    """(intensity the emulator saw, its raw words, the csim's raw words, overflow counts) per model."""
    spills = SpillBatch.draw(evaluation_seeds(SPILLS))
    out = {}
    for name, p in projects.items():
        ctl = EmulatedController(load_ir(p))
        with torch.no_grad():
            run_loop(ctl, spills)
        out[name] = (ctl.inputs, ctl.raw, run_csim(build_csim(p, build_type=""), ctl.inputs), ctl.overflows())
    return out


@pytest.mark.parametrize("name", list(MODELS))
def test_emulator_equals_csim_bit_for_bit(loops: dict, name: str) -> None:
    inputs, raw, csim, _ = loops[name]
    assert inputs.shape == raw.shape == (SPILLS, 430)
    assert len(np.unique(raw)) > 20, "the controller must act, or equality proves little"
    acc = compare(raw, csim)
    assert acc.bit_exact, acc.summary()


@pytest.mark.parametrize("name", list(MODELS))
def test_misrounded_emulator_fails_the_check(projects: dict, loops: dict, name: str) -> None:
    inputs, _, csim, _ = loops[name]
    em = Emulator(projects[name], SPILLS, misround=True)
    em.reset()
    raw = np.stack([em.step(inputs[:, t])[1] for t in range(inputs.shape[1])], 1)
    acc = compare(raw, csim)
    assert not acc.bit_exact
    m = acc.first[0]
    assert raw[m.spill, m.step] == m.emulator != m.csim == csim[m.spill, m.step]
    assert "NOT bit-exact" in acc.summary() and f"spill {m.spill}, step {m.step}" in acc.summary()


def test_the_feedback_tcn_follows_its_float_model_through_its_action(projects: dict, loops: dict) -> None:
    """The converted feedback TCN computes what the float one does on the same intensities, and
    its action channel is live: the float model with that channel's weights zeroed does not (a
    conversion that dropped or misplaced the action input would pass bit-exactness, not this)."""
    from spill_hls.hls.vectors import float_actions
    from spill_hls.ir.precision import Precision

    inputs, raw, _, _ = loops["tcn_feedback"]
    fixed = raw * Precision.parse(load_ir(projects["tcn_feedback"]).output.precision).lsb
    model = _tcn_feedback()
    err = np.max(np.abs(fixed - float_actions(model, inputs)))
    with torch.no_grad():
        model.convs[0].weight[:, 1].zero_()
    blind = np.max(np.abs(fixed - float_actions(model, inputs)))
    assert err < 1e-4 and blind > 0.1, (err, blind)


def test_overflows_are_counted_where_they_happen(projects: dict, loops: dict) -> None:
    wide = loops["gru"][3]
    assert all(wide[k] == (0, 0) for k in wide if k.endswith(".accum"))  # exact accumulators
    assert wide["embed_error_out"][0] > 0 and wide["embed_error_out"][1] == 0  # e ~ -1 early, x 30: AP_SAT
    narrow = loops["gru_narrow"][3]
    assert narrow["embed_error.accum"][1] > 0 and narrow["embed_error.accum"][0] == 0  # AP_WRAP: wraps
    assert Emulator(projects["gru"], 2).all_fast and not Emulator(projects["gru_narrow"], 2).all_fast
    assert loops["pid"][3]["output"] == (0, 0)  # the clamp keeps the output word in range


def test_reset_clears_only_the_chosen_spills(projects: dict, loops: dict) -> None:
    inputs = loops["gru"][0][:2]
    em = Emulator(projects["gru"], 2)
    em.reset()
    first = np.stack([em.step(inputs[:, t])[1] for t in range(50)], 1)
    em.reset([0])  # spill 0 starts again, spill 1 carries on
    x = np.stack([inputs[0, :50], inputs[1, 50:100]])
    again = np.stack([em.step(x[:, t])[1] for t in range(50)], 1)
    np.testing.assert_array_equal(again[0], first[0])
    ref = Emulator(projects["gru"], 1)
    ref.reset()
    whole = np.concatenate([ref.step(inputs[1:2, t])[1] for t in range(100)])
    np.testing.assert_array_equal(again[1], whole[50:])


def test_bad_inputs_are_refused(projects: dict) -> None:
    em = Emulator(projects["pid"], 3)
    with pytest.raises(ValueError, match="shape"):
        em.step(np.zeros(4))
    with pytest.raises(IndexError):
        em.reset([3])


@pytest.mark.parametrize("name", list(MODELS))
def test_gaps_and_glitches_emulator_equals_csim(projects: dict, name: str) -> None:
    """Review H3's stress spills (a beam gap, a lost beam, no beam, a floor, a zero and a ceiling
    sample; the observer's in tests/test_observer_gaps.py) for every other kind, raw words."""
    ir = load_ir(projects[name])
    spills = stress_spills(430, floor=Precision.parse(ir.input_precision).min_value + 1.0, ceiling=1.0e6)
    em = Emulator(ir, len(spills))
    em.reset()
    raw = np.stack([em.step(spills[:, t])[1] for t in range(spills.shape[1])], 1)
    acc = compare(raw, run_csim(build_csim(projects[name], build_type=""), spills))
    assert acc.bit_exact, acc.summary()
