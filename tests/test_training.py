"""Training on a few spills: grid search, PID+GD, GRU/TCN+SL, determinism, and the CLI."""

import json

import pytest
import torch

from spill_hls.cli import main
from spill_hls.controllers import PIDController
from spill_hls.loop import run_loop
from spill_hls.sim.sets import training_seeds
from spill_hls.training.grid import PIDGrid, grid_scores, train_pid_grid
from spill_hls.training.losses import reg_loss, sdf_loss, sl_loss, spill_loss, surrogate_loss
from spill_hls.training.pid_gd import PIDGDConfig, train_pid_gd
from spill_hls.training.spills import draw
from spill_hls.training.supervised import SLConfig, train_supervised

TINY_GRID = PIDGrid((0.0, 0.2), (0.1, 0.4), (0.0, 0.2))


def test_losses_on_a_flat_spill_are_zero():
    flat = torch.ones(3, 10)
    assert sl_loss(flat) == 0 and spill_loss(flat, 0.5) == 0 and surrogate_loss(flat) == 0
    assert sdf_loss(flat) == pytest.approx(0.0, abs=1e-6)
    assert sdf_loss(torch.tensor([[2.0, 0.0]])) == pytest.approx(0.5)  # SDF = 1 / 2
    assert reg_loss(torch.tensor([1.0, 2.0]), torch.tensor([0.5, 2.5])) == pytest.approx(1.0)


def test_grid_batch_equals_separate_runs():
    seeds = training_seeds(2)
    trip, score = grid_scores(TINY_GRID, seeds, max_batch=6)  # forces several pieces
    assert trip.shape == (8, 3)
    with torch.no_grad():
        for k in (0, 5):
            pid = PIDController(*trip[k].tolist())
            alone = run_loop(pid, draw(seeds)).sdf.double().mean()
            assert score[k].item() == pytest.approx(alone.item(), abs=1e-5)


def test_grid_search_picks_the_best_triplet():
    result = train_pid_grid(2, grid=TINY_GRID, n_val=2)
    _, score = grid_scores(TINY_GRID, training_seeds(2))
    assert result.provenance["train_sdf"] == pytest.approx(score.max().item())
    assert result.controller.gp.numel() == 1
    assert result.provenance["grid_triplets"] == 8


def test_pid_gd_moves_gains_and_keeps_them_nonnegative():
    cfg = PIDGDConfig(train_spills=2, steps=2, batch=2, val_spills=2, val_every=2)
    result = train_pid_gd(cfg, progress=False)
    gains = result.controller.gains()
    assert gains != cfg.init and min(gains) >= 0
    assert len(result.history) == 2 and "validation_sdf" in result.provenance


@pytest.mark.parametrize("kind", ["gru", "tcn"])
def test_supervised_is_deterministic_for_a_seed(kind):
    gru = kind == "gru"
    cfg = SLConfig(
        kind=kind, hidden=4 if gru else 2, train_spills=2, steps=2 if gru else 1, val_spills=2, val_every=1
    )
    a = train_supervised(cfg, progress=False)
    b = train_supervised(cfg, progress=False)
    for (ka, va), (kb, vb) in zip(
        a.controller.state_dict().items(), b.controller.state_dict().items(), strict=True
    ):
        assert ka == kb and torch.equal(va, vb)
    assert a.history[0]["loss"] > 0 and a.provenance["train_spills"] == 2
    if gru:
        c = train_supervised(SLConfig(**{**cfg.__dict__, "seed": 1}), progress=False)
        assert not torch.equal(c.controller.head.weight, a.controller.head.weight)


def test_supervised_loss_choice():
    cfg = SLConfig(hidden=2, train_spills=2, steps=1, val_spills=2, loss="sdf")
    result = train_supervised(cfg, progress=False)
    assert result.provenance["loss"] == "1 - mean SDF" and 0 < result.history[0]["loss"] < 1
    with pytest.raises(ValueError, match="loss must be"):  # refused before any work
        SLConfig(loss="l3")
    with pytest.raises(ValueError, match="schedule must be"):
        SLConfig(schedule="step")


def test_experiment_cells_train_with_the_budgets_loss_and_rate():
    from dataclasses import replace

    from spill_hls.training.experiments import Budget, Cell, train_cell

    budget = replace(Budget.quick(), sl_loss="sl", sl_schedule="cosine")
    wide = Cell("gru", 2, hidden=32)
    prov = train_cell(wide, budget, torch.device("cpu"), progress=False).provenance
    assert prov["loss"].startswith("L_SL") and prov["training"]["schedule"] == "cosine"
    assert prov["training"]["lr"] == pytest.approx(budget.sl_lr / 2**0.5)  # sqrt(16 / 32)
    prov = train_cell(
        Cell("tcn", 2, hidden=4), replace(budget, sl_loss="sdf"), torch.device("cpu"), progress=False
    ).provenance
    assert prov["loss"] == "1 - mean SDF" and prov["training"]["lr"] == budget.sl_lr


def test_cli_train_then_evaluate(tmp_path, capsys):
    out = tmp_path / "g.pt"
    argv = ["train", "gru", "--hidden", "4", "--train-spills", "2", "--steps", "1", "--quiet", "-o", str(out)]
    assert main(argv) == 0
    assert "181 parameters" in capsys.readouterr().out  # 9*16 + 9*4 + 1
    payload = torch.load(out, weights_only=True)
    assert payload["provenance"]["command"].startswith("spill-hls train gru --hidden 4")
    assert payload["provenance"]["loss"].startswith("L_SL")  # the paper's loss by default
    sdf_out = tmp_path / "s.pt"
    assert main(argv[:-1] + [str(sdf_out), "--loss", "sdf", "--schedule", "cosine"]) == 0
    prov = torch.load(sdf_out, weights_only=True)["provenance"]
    assert prov["loss"] == "1 - mean SDF" and prov["training"]["schedule"] == "cosine"
    assert "--loss sdf --schedule cosine" in prov["command"]
    capsys.readouterr()
    assert main(["evaluate", str(out), "--spills", "3", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["spills"] == 3
    assert {"sdf_mean", "sdf_std", "open_loop_sdf_mean"} <= summary.keys()
    assert main(argv) == 2  # exists, no --force
    assert capsys.readouterr().err.strip().startswith("error: ")


@pytest.mark.parametrize(
    "argv",
    [
        ["train", "gru", "--train-spills", "0", "-o", "x.pt"],
        ["train", "gru", "--clip", "100", "-o", "x.pt"],
        ["train", "gru", "-o", "x.txt"],
        ["evaluate", "builtin:no-such"],
        ["evaluate", "builtin:pid", "--spills", "2000"],
    ],
)
def test_cli_bad_input_is_one_error_line(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")


def test_cli_unknown_loss_is_one_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "gru", "--loss", "l2", "-o", "x.pt"])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.strip() == (
        "error: argument --loss: invalid choice: 'l2' (choose from 'sl', 'sdf')"
    )


def test_evaluate_plot_draws_figure2(tmp_path, capsys):
    png = tmp_path / "f2.png"
    assert main(["evaluate", "builtin:pid", "--spills", "3", "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["evaluate", "builtin:pid", "--spills", "3", "--plot", str(png)]) == 2
