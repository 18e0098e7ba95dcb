"""The LRU student: its sequence form is its step form, it saves and loads, it distils, and the CLI
refuses what it cannot do."""

from __future__ import annotations

import copy

import pytest
import torch
from _cli import run_cli

from spill_hls.artifact import load_model, save_model
from spill_hls.controllers import KINDS, LRUController
from spill_hls.training.distill import DistillConfig, distill


def test_sequence_form_equals_the_step_form() -> None:
    torch.manual_seed(0)
    lru = LRUController(width=8, free=4)
    errors, prev = 0.2 * torch.randn(3, 80), 2.0 * torch.randn(3, 80)
    whole = lru.sequence_actions(errors, prev)
    lru.reset_state(3, torch.device("cpu"), torch.float32)
    steps = []
    for k in range(80):
        lru.take_applied(prev[:, k])
        steps.append(lru.step_error(errors[:, k]))
    torch.testing.assert_close(torch.stack(steps, 1), whole, atol=1e-5, rtol=1e-5)


def test_float64_inputs_act_as_float32_ones() -> None:
    """Spills drawn in float64 (or a float64 copy of the model) give the float32 actions to rounding."""
    torch.manual_seed(1)
    lru = LRUController(width=8, free=4)
    errors, prev = 0.2 * torch.randn(2, 40), 2.0 * torch.randn(2, 40)
    single = lru.sequence_actions(errors, prev)
    wide = lru.sequence_actions(errors.double(), prev.double())
    assert wide.dtype == torch.float64
    torch.testing.assert_close(wide.float(), single)
    double = copy.deepcopy(lru).double()
    double.reset_state(2, torch.device("cpu"), torch.float64)
    steps = []
    for k in range(40):
        double.take_applied(prev[:, k].double())
        steps.append(double.step_error(errors[:, k].double()))
    torch.testing.assert_close(torch.stack(steps, 1).float(), single, atol=1e-5, rtol=1e-5)


def test_modes_start_at_the_mains_lines_and_stay_stable() -> None:
    lru = LRUController(width=4, free=2, lines=(60.0, 180.0), line_tau=0.05, dt=1e-4)
    lam, gain = lru.poles()
    assert lru.modes == 2 + 5 + 2
    freqs = lam.angle()[:2] / (2 * torch.pi * 1e-4)
    torch.testing.assert_close(freqs, torch.tensor([60.0, 180.0]))
    assert bool((lam.abs() < 1).all()) and bool((gain > 0).all())


def test_saves_loads_and_acts_the_same(tmp_path) -> None:
    lru = LRUController(width=6, free=3, clip=20.0, lines=(60.0, 180.0), slow_taus=(1e-2,))
    assert lru.modes == 2 + 1 + 3
    path = save_model(tmp_path / "lru.pt", lru, {"method": "test"})
    back = load_model(path)
    assert isinstance(back, LRUController) and back.hyperparameters() == lru.hyperparameters()
    assert KINDS["lru"] is LRUController
    e = 0.3 * torch.randn(2, 20)
    outs = []
    for c in (lru, back):
        c.reset_state(2, torch.device("cpu"), torch.float32)
        outs.append(torch.stack([c.step_error(e[:, k]) for k in range(20)], 1))
    torch.testing.assert_close(outs[0], outs[1])


@pytest.mark.parametrize(
    "bad",
    [
        {"width": 0},
        {"free": -1},
        {"lines": (6000.0,)},
        {"line_tau": 0.0},
        {"slow_taus": (1e-5,)},
        {"lines": (), "slow_taus": (), "free": 0},
    ],
)
def test_bad_hyperparameters_are_refused(bad) -> None:
    with pytest.raises(ValueError):
        LRUController(**bad)


def test_distils_from_the_observer() -> None:
    cfg = DistillConfig(
        kind="lru", hidden=4, rounds=2, train_spills=6, spills_per_round=3, epochs=1, val_spills=2
    )
    res = distill(cfg, progress=False)
    assert isinstance(res.controller, LRUController)
    assert res.provenance["method"] == "lru-distill" and len(res.history) == 2


def test_cli_lru_needs_a_teacher(tmp_path, capsys) -> None:
    code, _, err = run_cli(capsys, "train", "lru", "-o", tmp_path / "m.pt")
    assert code == 2 and "pass --teacher" in err
    assert not (tmp_path / "m.pt").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("gru", "--free", "2"), "are for lru trained from scratch"),
        (("lru", "--teacher", "builtin:observer", "--lines", "60,x"), "must be numbers"),
        (
            ("lru", "--teacher", "builtin:observer", "--lines", "none", "--slow-taus", "none", "--free", "0"),
            "one mode",
        ),
    ],
)
def test_cli_refuses_bad_lru_architectures(tmp_path, capsys, args, message) -> None:
    code, _, err = run_cli(capsys, "train", *args, "-o", tmp_path / "m.pt")
    assert code == 2 and err.count("\n") == 1 and message in err
