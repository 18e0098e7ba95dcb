"""A GRU built from an LRU computes the LRU's modes, its head is the ridge fit, distillation
starts from it, and the CLI takes an LRU as a GRU's --init."""

from __future__ import annotations

import pytest
import torch
from _cli import one_error_line, run_cli

from spill_hls.artifact import read_artifact, save_model
from spill_hls.controllers import LRUController
from spill_hls.sim.sets import training_seeds
from spill_hls.training.distill import DistillConfig, distill
from spill_hls.training.lru_to_gru import gru_from_lru, lru_states


def small_lru() -> LRUController:
    torch.manual_seed(0)
    return LRUController(width=4, free=2)


def test_the_gru_cell_is_the_lru_recurrence_for_small_states() -> None:
    """Driven by the same errors and applied actions, h = scale x (Re z, Im z) to tanh's curvature."""
    lru = small_lru()
    gru, _ = gru_from_lru(lru, seeds=training_seeds(3), state_rms=1e-3)
    assert gru.hidden == 2 * lru.modes
    errors, applied = 0.2 * torch.randn(2, 60), 2.0 * torch.randn(2, 60)
    for c in (lru, gru):
        c.reset_state(2, torch.device("cpu"), torch.float32)
    z, h = [], []
    with torch.no_grad():
        for k in range(60):
            for c in (lru, gru):
                c.step_error(errors[:, k])
                c.take_applied(applied[:, k])
            z.append(lru.mode_states())
            h.append(gru._h.clone())
    z, h = torch.stack(z, 1), torch.stack(h, 1)
    scale = (h * z).sum((0, 1)) / z.square().sum((0, 1))  # one factor per state, fitted
    assert bool((scale > 0).all())
    misfit = (h - z * scale).norm(dim=(0, 1)) / h.norm(dim=(0, 1))
    assert float(misfit.max()) < 1e-4


def test_the_head_is_the_least_squares_fit_without_ridge() -> None:
    lru = small_lru()
    seeds = training_seeds(3)
    gru, fit = gru_from_lru(lru, seeds=seeds, ridge=0.0)
    _, regularised = gru_from_lru(lru, seeds=seeds, ridge=1e-2)
    z, actions = lru_states(lru, seeds)
    assert fit["action_rms"] == pytest.approx(float(actions.std()))
    assert fit["head_rms_residual"] < regularised["head_rms_residual"] < fit["action_rms"]
    assert regularised["head_norm"] < fit["head_norm"]
    assert float(gru.head.weight.detach().norm()) == pytest.approx(
        fit["head_norm"], rel=1e-5
    )  # the fit is the head
    with pytest.raises(ValueError):
        gru_from_lru(lru, seeds=seeds, state_rms=1.5)


def test_distillation_starts_from_the_given_student() -> None:
    lru = small_lru()
    gru, _ = gru_from_lru(lru, seeds=training_seeds(3))
    cfg = DistillConfig(
        hidden=gru.hidden, train_spills=3, rounds=1, epochs=1, spills_per_round=3, val_spills=4, lr=1e-9
    )
    before = {k: v.clone() for k, v in gru.state_dict().items()}
    result = distill(cfg, progress=False, start=gru)
    assert result.provenance["start"] == gru.summary()
    trained = result.controller.state_dict()
    for k, v in gru.state_dict().items():  # the start itself is not trained, a copy is ...
        assert v is not trained[k]
        torch.testing.assert_close(v, before[k])
        # ... and at lr 1e-9 the copy stays where the start was (a fresh student would not)
        torch.testing.assert_close(trained[k], before[k], atol=1e-6, rtol=0)
    with pytest.raises(ValueError, match="not a gru of size 16"):
        distill(DistillConfig(hidden=16, train_spills=3, rounds=1), progress=False, start=gru)


def test_cli_takes_an_lru_as_a_gru_init(capsys, tmp_path) -> None:
    lru = save_model(tmp_path / "lru.pt", small_lru(), {"method": "test"})
    modes = LRUController(width=4, free=2).modes
    args = ("--teacher", "builtin:observer", "--init", lru, "--train-spills", "3", "--rounds", "1")
    code, out, err = run_cli(
        capsys,
        "train",
        "gru",
        "--hidden",
        2 * modes,
        *args,
        "--epochs",
        "1",
        "--quiet",
        "-o",
        tmp_path / "g.pt",
    )
    assert code == 0, err
    assert f"GRU-{2 * modes} from the LRU's {modes} modes" in out
    prov = read_artifact(tmp_path / "g.pt")["provenance"]
    assert prov["start"].startswith(f"GRU(hidden={2 * modes})") and prov["training"]["lr"] == 3e-4
    assert f"--init {lru}" in prov["command"]
    line = one_error_line(capsys, "train", "gru", "--hidden", "16", *args, "-o", tmp_path / "h.pt")
    assert f"has {modes} modes: the GRU that starts as it has --hidden {2 * modes}" in line
    line = one_error_line(
        capsys, "train", "gru", "--hidden", 2 * modes, *args, "--clip", "5", "-o", tmp_path / "c.pt"
    )
    assert "--clip: a distillation from --init keeps its start's" in line
