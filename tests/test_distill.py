"""Distillation: the teacher-forced sequence is the controller's own step, the teacher shadows."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from spill_hls.artifact import load_model, load_model_with_payload, save_model
from spill_hls.controllers import GRUController, HarmonicObserver, ObserverParams, TCNController
from spill_hls.loop import run_loop
from spill_hls.sim.sets import training_seeds
from spill_hls.training.distill import DistillConfig, distill, sequence_actions, shadow_rollout
from spill_hls.training.spills import draw

torch.set_num_threads(1)


def test_sequence_actions_equal_the_step_by_step_controller() -> None:
    torch.manual_seed(0)
    student = GRUController(hidden=6)
    spills = draw(training_seeds(3))
    errors, prev, _ = shadow_rollout(student, HarmonicObserver(params=ObserverParams(bank=1)), spills, 0.0)
    with torch.no_grad():
        loop = run_loop(student, spills)  # beta = 0: the student alone, as deployed
        seq = sequence_actions(student, errors, prev)
    assert torch.allclose(loop.action, seq, atol=1e-6)
    assert torch.equal(prev[:, 1:], loop.action[:, :-1]) and torch.all(prev[:, 0] == 0)


@pytest.mark.parametrize("feedback", [False, True])
def test_tcn_sequence_actions_equal_the_step_by_step_controller(feedback: bool) -> None:
    torch.manual_seed(0)
    student = TCNController(channels=5, dilations=(1, 2, 4), feedback=feedback)
    spills = draw(training_seeds(3))
    errors, prev, _ = shadow_rollout(student, HarmonicObserver(params=ObserverParams(bank=1)), spills, 0.0)
    with torch.no_grad():
        loop = run_loop(student, spills)
        seq = sequence_actions(student, errors, prev)
        other = sequence_actions(student, errors, prev + 1.0)  # the action input is read, or not
    assert torch.allclose(loop.action, seq, atol=1e-5)
    assert torch.allclose(loop.action, other, atol=1e-5) != feedback


def test_teacher_labels_equal_the_teacher_alone_when_it_acts() -> None:
    """beta = 1: the applied action is the teacher's, so its labels are its own closed loop."""
    spills = draw(training_seeds(3))
    teacher = HarmonicObserver(params=ObserverParams(bank=1))
    _, _, labels = shadow_rollout(GRUController(hidden=4), teacher, spills, 1.0)
    with torch.no_grad():
        alone = run_loop(HarmonicObserver(params=ObserverParams(bank=1)), spills).action
    assert torch.allclose(labels, alone, atol=1e-3)  # the float32 rounding of the applied action


def test_residual_teacher_labels_equal_it_alone_when_it_acts() -> None:
    """The observer with its residual GRU proposes, then commits what was applied: at beta = 1
    its labels are its own closed loop, so it can teach a student in its place."""
    spills = draw(training_seeds(3))
    teacher = load_model("builtin:observer-gru16")
    _, _, labels = shadow_rollout(GRUController(hidden=4), teacher, spills, 1.0)
    with torch.no_grad():
        alone = run_loop(load_model("builtin:observer-gru16"), spills).action
    assert torch.allclose(labels, alone, atol=1e-3)
    _, _, half = shadow_rollout(GRUController(hidden=4), teacher, spills, 0.5)
    assert not torch.allclose(half, alone, atol=1e-2)  # a student acting changes what it labels


def test_distill_runs_and_records(tmp_path) -> None:
    teacher = save_model(tmp_path / "t.pt", HarmonicObserver(params=ObserverParams(bank=1)))
    small = {"train_spills": 4, "spills_per_round": 2, "epochs": 1, "val_spills": 2, "teacher": str(teacher)}
    res = distill(DistillConfig(hidden=4, rounds=2, **small), progress=False)
    assert [h["round"] for h in res.history] == [1, 2] and res.history[-1]["beta"] == 0.0
    assert res.provenance["method"] == "gru-distill" and 0 < res.provenance["validation_sdf"] <= 1
    tcn = distill(DistillConfig(kind="tcn", hidden=3, rounds=1, **small), progress=False)
    assert tcn.provenance["method"] == "tcn-distill" and tcn.controller.kind == "tcn"
    assert isinstance(tcn.controller, TCNController) and tcn.controller.feedback  # the default
    with pytest.raises(ValueError, match="teacher"):
        distill(DistillConfig(teacher="builtin:pid", rounds=1, train_spills=2, val_spills=2), progress=False)
    with pytest.raises(ValueError, match="beta"):
        DistillConfig(beta=2.0)


def test_distill_over_randomised_machines(tmp_path, capsys) -> None:
    """--randomize: the training spills are split among the machines, each round rolls out on
    every one of them (the teacher's strict SpillConfig check lifted), and the machines are recorded."""
    from _cli import one_error_line

    from spill_hls.training.observer_tune import Randomization

    teacher = save_model(tmp_path / "t.pt", HarmonicObserver(params=ObserverParams(bank=1)))
    machines = Randomization(choices=(("latency", (2, 3)),), configs=2)
    cfg = DistillConfig(
        hidden=3, rounds=1, train_spills=4, spills_per_round=4, epochs=1, val_spills=2, teacher=str(teacher)
    )
    res = distill(replace(cfg, randomize=machines), progress=False)
    assert res.provenance["machines"] == [{}, {"latency": 3}]  # latency 2 is the nominal machine's
    assert res.history[0]["samples"] == 4  # 2 spills of each machine
    assert distill(cfg, progress=False).provenance["machines"] == []
    with pytest.raises(ValueError, match="cannot go to 2 machines"):
        distill(replace(cfg, train_spills=1, randomize=machines), progress=False)
    line = one_error_line(
        capsys, "train", "pid-grid", "--randomize", "latency=2|3", "-o", str(tmp_path / "x.pt")
    )
    assert "--randomize is for train observer, gru, tcn or observer-gru" in line


def test_cli_distil_then_fine_tune(capsys, tmp_path) -> None:
    from _cli import one_error_line, run_cli

    teacher = save_model(tmp_path / "t.pt", HarmonicObserver(params=ObserverParams(bank=1)))

    def cli(*args: str) -> tuple[int, str, str]:
        """`spill-hls train gru --hidden 4 --train-spills 3 --quiet ARGS`, in this process."""
        return run_cli(capsys, "train", "gru", "--hidden", "4", "--train-spills", "3", "--quiet", *args)

    student = tmp_path / "s.pt"
    code, _, err = cli("--teacher", str(teacher), "--rounds", "1", "-o", str(student))
    assert code == 0, err
    code, _, err = cli("--init", str(student), "--steps", "1", "--batch", "3", "-o", str(tmp_path / "f.pt"))
    assert code == 0, err
    line = one_error_line(capsys, "train", "gru", "--hidden", "8", "--init", student, "-o", tmp_path / "g.pt")
    assert "has size 4" in line
    line = one_error_line(capsys, "train", "gru", "--teacher", "builtin:pid", "-o", tmp_path / "h.pt")
    assert "--teacher must be an observer" in line


def test_cli_tcn_feedback_is_the_distilled_default(capsys, tmp_path) -> None:
    """train tcn --teacher: a TCN that reads its previous action unless --no-feedback; the flag is
    recorded, kept through model.pt, and refused where it means nothing."""
    from _cli import one_error_line, run_cli

    teacher = save_model(tmp_path / "t.pt", HarmonicObserver(params=ObserverParams(bank=1)))
    base = ("train", "tcn", "--hidden", "3", "--dilations", "1,2", "--train-spills", "3", "--quiet")
    base += ("--teacher", str(teacher), "--rounds", "1")
    for flag, want in (((), True), (("--no-feedback", "--action-noise", "0.15"), False)):
        out = tmp_path / f"tcn{want}.pt"
        code, _, err = run_cli(capsys, *base, *flag, "-o", str(out))
        assert code == 0, err
        tcn, payload = load_model_with_payload(out)
        assert isinstance(tcn, TCNController) and tcn.feedback is want
        assert tcn.convs[0].in_channels == (2 if want else 1)
        assert ("--no-feedback" in payload["provenance"]["command"]) is not want
        assert payload["provenance"]["training"]["action_noise"] == (0.3 if want else 0.15)
    line = one_error_line(capsys, *base, "--rounds", "41", "-o", tmp_path / "x.pt")
    assert "--rounds must be in [1, 40]" in line
    line = one_error_line(capsys, "train", "gru", "--action-noise", "0.1", "-o", tmp_path / "x.pt")
    assert "--action-noise is for a distillation" in line
    line = one_error_line(capsys, *base, "--action-noise", "-1", "-o", tmp_path / "x.pt")
    assert "--action-noise must be finite and >= 0" in line
    line = one_error_line(capsys, "train", "tcn", "--feedback", "-o", tmp_path / "x.pt")
    assert "--feedback/--no-feedback is for tcn distilled from scratch" in line
    line = one_error_line(
        capsys, "train", "gru", "--no-feedback", "--teacher", teacher, "-o", tmp_path / "x.pt"
    )
    assert "--feedback/--no-feedback is for tcn" in line


def test_truncated_loop_keeps_the_forward_and_cuts_the_gradient() -> None:
    """run_loop(truncate=K): the same traces; the loss's gradient wrt an early action sees only K cycles."""
    from spill_hls.sim import SpillConfig
    from spill_hls.training.losses import sdf_loss

    torch.manual_seed(0)
    cfg = SpillConfig(cycles=40)
    spills = draw([1, 2, 3], cfg)
    student = GRUController(hidden=4)
    full = run_loop(student, spills)
    cut = run_loop(student, spills, truncate=8)
    assert torch.equal(full.intensity, cut.intensity) and torch.equal(full.action, cut.action)
    # gradients: finite and different from the full backpropagation
    grads = []
    for trunc in (None, 8):
        student.zero_grad()
        sdf_loss(run_loop(student, spills, truncate=trunc).intensity).backward()
        grads.append(student.head.weight.grad.clone())
    assert all(torch.isfinite(g).all() for g in grads) and not torch.allclose(grads[0], grads[1])
    with pytest.raises(ValueError, match="truncate"):
        run_loop(student, spills, truncate=0)


def test_fit_loss_weights_the_increments_of_the_error() -> None:
    """A jitter around the labels costs more than a constant offset of the same rms once smooth > 0."""
    from spill_hls.training.distill import fit_loss

    labels = torch.zeros(2, 50)
    offset = torch.full((2, 50), 0.5)
    jitter = 0.5 * (-1.0) ** torch.arange(50).float().expand(2, 50)
    assert torch.isclose(fit_loss(offset, labels, 0.0), fit_loss(jitter, labels, 0.0))
    assert torch.isclose(fit_loss(offset, labels, 10.0), torch.tensor(0.25))
    assert torch.isclose(fit_loss(jitter, labels, 10.0), torch.tensor(0.25 + 10.0 * 1.0))


def test_train_tcn_takes_dilations_up_to_a_spill(capsys, tmp_path) -> None:
    """--dilations reaches a whole spill (a distilled TCN needs more than one mains period);
    beyond 512 samples, or for another method, it is refused in one line."""
    from _cli import one_error_line

    from spill_hls.artifact import load_model
    from spill_hls.cli import main

    out = tmp_path / "tcn.pt"
    argv = ["train", "tcn", "--dilations", "1,4,32,128", "--hidden", "3", "--train-spills", "2"]
    assert main([*argv, "--steps", "1", "--batch", "2", "--quiet", "-o", str(out)]) == 0
    tcn = load_model(out)
    assert isinstance(tcn, TCNController) and tcn.dilations == (1, 4, 32, 128) and tcn.receptive_field == 331
    assert "exceeds 512" in one_error_line(capsys, "train", "tcn", "--dilations", "256,256", "-o", str(out))
    line = one_error_line(capsys, "train", "gru", "--dilations", "1,2", "-o", str(out))
    assert "--dilations is for tcn" in line
    assert "integers" in one_error_line(capsys, "train", "tcn", "--dilations", "1,x", "-o", str(out))
    for teacher in ([], ["--teacher", "builtin:observer"]):  # a TCN's channels, both recipes
        line = one_error_line(capsys, "train", "tcn", "--hidden", "300", *teacher, "-o", str(out))
        assert "tcn with --hidden 300: channels in [1, 256]" in line


def test_fine_tune_keeps_its_start_when_no_step_validates_better(tmp_path) -> None:
    """A fine-tune (--init) validates its start first: a run that only makes the network worse
    (here a learning rate that wrecks it) returns the start's weights, not the least bad step's."""
    from spill_hls.training.supervised import SLConfig, train_supervised

    torch.manual_seed(0)
    start = save_model(tmp_path / "s.pt", GRUController(hidden=4))
    cfg = SLConfig(hidden=4, train_spills=4, steps=2, batch=4, lr=10.0, val_spills=4, val_every=1, loss="sdf")
    res = train_supervised(replace(cfg, init=str(start)), progress=False)
    assert res.history[0] == {"step": 0, "val_sdf": res.provenance["validation_sdf"]}
    assert res.provenance["best_step"] == 0
    for name, value in load_model(start).state_dict().items():
        assert torch.equal(res.controller.state_dict()[name], value), name


def test_a_start_that_ran_with_autograd_is_copied(tmp_path) -> None:
    """A start whose state still holds an autograd graph (it last stepped outside no_grad)
    cannot be deep-copied as it is; distill detaches its state first."""
    teacher = save_model(tmp_path / "t.pt", HarmonicObserver(params=ObserverParams(bank=1)))
    start = TCNController(channels=3, dilations=(1, 2), feedback=True)
    start.reset_state(2, torch.device("cpu"), torch.float32)
    start.step_error(torch.zeros(2))  # with gradients: its line buffers are non-leaf tensors
    cfg = DistillConfig(
        kind="tcn",
        hidden=3,
        dilations=(1, 2),
        train_spills=2,
        rounds=1,
        epochs=1,
        val_spills=2,
        teacher=str(teacher),
    )
    assert distill(cfg, progress=False, start=start).controller.feedback
