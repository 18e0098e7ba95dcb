"""Distilling the harmonic observer into a GRU: DAgger with the observer as teacher.

Each round rolls the current policy out in the closed loop on training spills (a mix of teacher
and student: beta of the teacher's action, decaying to 0, so later rounds are the student's own
trajectories) while the teacher shadows it: it reads the same samples and replays the action
actually applied, so its label is what the observer would do from *this* history. The student
is then fitted to all labels gathered so far with its whole 430-tick sequence at once
(teacher-forced: the inputs are the recorded errors and applied actions), which runs the GRU as
one fused torch.nn.GRU call instead of 430 cells and a spill model. The previous-action input
gets noise during fitting, so the student cannot just copy it (the failure of plain behaviour
cloning in the review). The result can be fine-tuned through the loop on 1 - SDF (`train gru
--init`).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import asdict, dataclass

import torch
from torch import nn
from torch.func import functional_call
from tqdm import tqdm

from spill_hls.controllers import GRUController, HarmonicObserver, limit_action
from spill_hls.sim import SpillBatch, SpillConfig, SpillModel
from spill_hls.sim.sets import training_seeds, validation_seeds
from spill_hls.training.common import TrainResult, seed_everything, tune_threads
from spill_hls.training.evaluate import per_spill_sdf
from spill_hls.training.spills import draw, subset


@dataclass(frozen=True)
class DistillConfig:
    """How a GRU is distilled from an observer (recorded in the model's provenance)."""

    hidden: int = 64
    train_spills: int = 1000
    rounds: int = 6                 #: DAgger rounds (rollout + fit)
    spills_per_round: int = 250     #: rollout spills per round, cycling through the training set
    beta: float = 0.5               #: teacher share of the applied action in round 1, then x0.5
    epochs: int = 8                 #: passes over the gathered data per round
    batch: int = 64
    lr: float = 3e-3
    action_noise: float = 0.5       #: std (A) of the noise on the previous-action input while fitting
    teacher: str = "builtin:observer"
    clip: float | None = None
    seed: int = 0
    val_spills: int = 200

    def __post_init__(self) -> None:
        for name in ("hidden", "train_spills", "rounds", "spills_per_round", "epochs", "batch",
                     "val_spills"):
            if getattr(self, name) < 1:
                raise ValueError(f"DistillConfig.{name} must be >= 1")
        if not 0.0 <= self.beta <= 1.0:
            raise ValueError(f"DistillConfig.beta must be in [0, 1], got {self.beta}")
        if not (self.lr > 0 and math.isfinite(self.lr)) or not self.action_noise >= 0:
            raise ValueError("DistillConfig.lr must be > 0 and action_noise >= 0")


@torch.no_grad()
def shadow_rollout(student: GRUController, teacher: HarmonicObserver, spills: SpillBatch,
                   beta: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Run beta * teacher + (1 - beta) * student in the loop; the teacher labels every tick.

    Returns (errors e_k, previous applied actions, teacher actions), each (B, T): exactly the
    inputs the student sees in deployment when it is the one acting (beta = 0).
    """
    model = SpillModel.for_spills(spills)
    state = model.initial_state(spills)
    student.reset(spills)
    teacher.reset(spills)
    applied = torch.zeros(spills.size, device=spills.device, dtype=spills.dtype)
    errors, prev, labels = [], [], []
    for _ in range(model.config.cycles):
        s = model.step(state, applied)
        prev.append(applied)
        label = teacher.propose(s).to(s.dtype)
        own = student.step(s)
        applied = limit_action(beta * label + (1.0 - beta) * own, student.clip)
        teacher.commit(applied)
        student._prev_action = applied.unsqueeze(-1)     # its input is what was applied
        errors.append(s - 1.0)
        labels.append(label)
    return torch.stack(errors, 1), torch.stack(prev, 1), torch.stack(labels, 1)


def sequence_actions(student: GRUController, errors: torch.Tensor, prev: torch.Tensor) -> torch.Tensor:
    """The student's actions over whole recorded sequences (B, T), in one fused GRU call.

    The same computation as T calls of `GRUController.step_error` with these inputs (the cell's
    own parameters run through torch.nn.GRU, which shares GRUCell's equations and gate order).
    """
    x = torch.cat([student.embed_error(errors.unsqueeze(-1)),
                   student.embed_action(prev.unsqueeze(-1))], -1)          # (B, T, 2H)
    gru = nn.GRU(x.shape[-1], student.hidden, batch_first=True).to(x)
    cell = student.cell
    params = {"weight_ih_l0": cell.weight_ih, "weight_hh_l0": cell.weight_hh,
              "bias_ih_l0": cell.bias_ih, "bias_hh_l0": cell.bias_hh}
    out, _ = functional_call(gru, params, (x,))
    return student.head(out).squeeze(-1)


def distill_gru(cfg: DistillConfig, spill_config: SpillConfig | None = None, *,
                device: str | torch.device = "cpu", progress: bool = True) -> TrainResult:
    """DAgger from the observer `cfg.teacher` into a GRU-H; the best validated student."""
    from spill_hls.artifact import load_model_with_payload

    tune_threads()
    device = torch.device(device)
    gen = seed_everything(cfg.seed)
    teacher = load_model_with_payload(cfg.teacher)[0]
    if not isinstance(teacher, HarmonicObserver):
        raise ValueError(f"the teacher must be an observer model, {cfg.teacher} is a {teacher.kind}")
    student = GRUController(hidden=cfg.hidden, clip=cfg.clip).to(device)
    seeds = training_seeds(cfg.train_spills)
    val_seeds = validation_seeds(cfg.val_spills)
    train = draw(seeds, spill_config, device=device)
    opt = torch.optim.Adam(student.parameters(), lr=cfg.lr)
    data: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = []
    history: list[dict[str, float]] = []
    best_sdf, best_state = -math.inf, None
    start, cursor = time.perf_counter(), 0
    bar = tqdm(total=cfg.rounds, desc=f"distil gru{cfg.hidden}", disable=not progress, leave=False)
    for rnd in range(cfg.rounds):
        idx = [(cursor + i) % cfg.train_spills for i in range(min(cfg.spills_per_round, cfg.train_spills))]
        cursor += len(idx)
        beta = cfg.beta * 0.5 ** rnd if rnd < cfg.rounds - 1 else 0.0
        data.append(shadow_rollout(student.eval(), teacher, subset(train, idx), beta))
        errors, prev, labels = (torch.cat(t) for t in zip(*data, strict=True))
        student.train()
        for _ in range(cfg.epochs):
            for piece in torch.randperm(errors.shape[0], generator=gen).split(cfg.batch):
                noisy = prev[piece] + cfg.action_noise * torch.randn(prev[piece].shape, generator=gen)
                loss = (sequence_actions(student, errors[piece], noisy) - labels[piece]).square().mean()
                opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(student.parameters(), 1.0)
                opt.step()
        val = float(per_spill_sdf(student, val_seeds, spill_config, device=device).mean())
        history.append({"round": rnd + 1, "beta": beta, "fit_mse": float(loss.detach()),
                        "samples": int(errors.shape[0]), "val_sdf": val})
        if val > best_sdf:
            best_sdf, best_state = val, copy.deepcopy(student.state_dict())
        bar.set_postfix(mse=f"{float(loss.detach()):.3f}", val_sdf=f"{val:.4f}")
        bar.update(1)
    bar.close()
    if best_state is not None:
        student.load_state_dict(best_state)
    wall = time.perf_counter() - start
    prov = {
        "method": "gru-distill", "training": asdict(cfg), "train_spills": cfg.train_spills,
        "training_seeds": [seeds[0], seeds[-1] + 1], "teacher": cfg.teacher,
        "loss": "mean squared difference to the teacher's action (DAgger)",
        "validation_seeds": [val_seeds[0], val_seeds[-1] + 1], "validation_spills": cfg.val_spills,
        "validation_sdf": best_sdf, "rounds": history, "wall_s": round(wall, 2), "device": str(device),
    }
    return TrainResult(student.cpu().eval(), prov, wall, history)
