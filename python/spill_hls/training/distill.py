"""Distilling the harmonic observer into a GRU, a TCN or an LRU: DAgger with the observer (or the
observer with its residual GRU) as teacher.

Each round rolls the current policy out in the closed loop on training spills (a mix of teacher
and student: beta of the teacher's action, decaying to 0, so later rounds are the student's own
trajectories) while the teacher shadows it: it reads the same samples and replays the action
actually applied, so its label is what the observer would do from *this* history. The student
is then fitted to all labels gathered so far with its whole 430-tick sequence at once
(teacher-forced: the inputs are the recorded errors and applied actions), which runs the GRU as
one call of the C++ sequence GRU (training.gru_kernel; the TCN as one causal convolution per
layer) instead of 430 steps and a spill model. The fit is measured where it matters: by the
intensity error the student's action error causes, through the model's impulse response
(`response_loss`). Every student reads the previous applied action beside the error (the TCN
unless `feedback` is off): the ripple is what the intensity shows minus what the student's own
correction did. That input gets noise during fitting, so the student cannot just copy it (the
failure of plain behaviour cloning in the review). The result can be
fine-tuned through the loop on 1 - SDF (`train gru --init`).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from spill_hls.controllers import GRUController, HarmonicObserver, LRUController, TCNController, limit_action
from spill_hls.controllers.base import TorchController
from spill_hls.controllers.residual import ObserverResidual
from spill_hls.sim import SpillBatch, SpillConfig, SpillModel
from spill_hls.sim.sets import training_seeds, validation_seeds
from spill_hls.training.common import TrainResult, seed_everything, tune_threads
from spill_hls.training.evaluate import per_spill_sdf
from spill_hls.training.gru_kernel import gru_sequence
from spill_hls.training.observer_tune import Randomization, changed_fields
from spill_hls.training.response import action_response
from spill_hls.training.spills import draw, subset

#: What can teach: the observer, and the observer with its residual network (both propose an
#: action for a sample and then commit the one applied, so they can shadow a student).
TEACHERS = (HarmonicObserver, ObserverResidual)

#: The kinds of student a teacher can be distilled into.
STUDENTS = ("gru", "tcn", "lru")


@dataclass(frozen=True)
class DistillConfig:
    """How a GRU is distilled from an observer (recorded in the model's provenance)."""

    kind: str = "gru"  #: the student: gru, tcn or lru
    hidden: int = 64  #: GRU hidden size (TCN: channels; LRU: readout width)
    train_spills: int = 1000
    #: DAgger rounds (rollout + fit); 12 gained a GRU-16 0.012 over 8, and past 10 nothing
    rounds: int = 12
    spills_per_round: int = 250  #: rollout spills per round, cycling through the training set
    beta: float = 0.5  #: teacher share of the applied action in round 1, then x0.5
    epochs: int = 20  #: passes over the gathered data per round
    batch: int = 64
    lr: float = 3e-3
    action_noise: float = 0.3  #: std (A) of the noise on the previous-action input while fitting
    loss: str = "response"  #: fit loss: "response" (the intensity error it causes) or "increments"
    mse_weight: float = 0.05  #: "response": weight of the plain squared action error beside it
    response_lags: int = 32  #: "response": length of the model's impulse response, ticks
    smooth: float = 30.0  #: "increments": weight of the tick-to-tick action increments
    #: GRU: the previous-action embedding's initial weights x this (a feedback TCN: its first
    #: layer's weights on the action)
    action_init_scale: float = 0.25
    lr_decay: float = 0.8  #: learning rate factor from one round to the next
    teacher: str = "builtin:observer"
    clip: float | None = None
    error_clip: tuple[float, float] | None = None  #: GRU: clamp of the error input (lo, hi)
    #: TCN: its layers' dilations (None: WHOLE_SPILL_DILATIONS)
    dilations: tuple[int, ...] | None = None
    #: TCN: its first layer also reads the previous applied action (0.874 validation where the
    #: error-only TCN stops at 0.77, bench/results/observer.md)
    feedback: bool = True
    #: roll out on a distribution of machines (domain randomisation); the spills are split among them
    randomize: Randomization = field(default_factory=Randomization)
    seed: int = 0
    val_spills: int = 200

    def __post_init__(self) -> None:
        for name in ("hidden", "train_spills", "rounds", "spills_per_round", "epochs", "batch", "val_spills"):
            if getattr(self, name) < 1:
                raise ValueError(f"DistillConfig.{name} must be >= 1")
        if self.kind not in STUDENTS:
            raise ValueError(f"DistillConfig.kind must be one of {sorted(STUDENTS)}, got {self.kind!r}")
        if not 0.0 <= self.beta <= 1.0:
            raise ValueError(f"DistillConfig.beta must be in [0, 1], got {self.beta}")
        if not (self.lr > 0 and math.isfinite(self.lr)) or not self.action_noise >= 0:
            raise ValueError("DistillConfig.lr must be > 0 and action_noise >= 0")
        if not (self.smooth >= 0 and math.isfinite(self.smooth)) or not 0 < self.lr_decay <= 1:
            raise ValueError("DistillConfig.smooth must be >= 0 and lr_decay in (0, 1]")
        if self.loss not in LOSSES:
            raise ValueError(f"DistillConfig.loss must be one of {list(LOSSES)}, got {self.loss!r}")
        weight_ok = self.mse_weight >= 0 and math.isfinite(self.mse_weight)
        if not weight_ok or not 2 <= self.response_lags <= 100:
            raise ValueError("DistillConfig.mse_weight must be >= 0 and response_lags in [2, 100]")
        if not (self.action_init_scale > 0 and math.isfinite(self.action_init_scale)):
            raise ValueError("DistillConfig.action_init_scale must be > 0")


#: The learning rate a distillation from a start defaults to: a tenth of a fresh student's. A GRU
#: started from an LRU climbs from it at 3e-4 (0.67 -> 0.86 validation SDF in 8 rounds); at 1e-3
#: one (with an unregularised head) fell to 0.04 and never recovered (bench/results/observer.md).
START_LR = 3e-4

#: A distilled TCN's dilations unless given: a 511-sample receptive field, a whole spill. With the
#: action input the paper's 59-sample window distils to 0.762 where this reaches 0.874 in 8 rounds
#: (bench/results/observer.md): the ripple's lines are resolved over more than one mains period.
WHOLE_SPILL_DILATIONS = (1, 2, 4, 8, 16, 32, 64, 128)

#: The fit losses a student can be distilled with.
LOSSES = ("response", "increments")


def make_student(cfg: DistillConfig) -> TorchController:
    """The untrained student of `cfg`: a GRU-H, a TCN with H channels or an LRU with an H-wide readout."""
    if cfg.kind == "tcn":
        dilations = WHOLE_SPILL_DILATIONS if cfg.dilations is None else cfg.dilations
        return TCNController(channels=cfg.hidden, dilations=dilations, clip=cfg.clip, feedback=cfg.feedback)
    if cfg.kind == "lru":
        return LRUController(width=cfg.hidden, clip=cfg.clip)
    return GRUController(hidden=cfg.hidden, clip=cfg.clip, error_clip=cfg.error_clip)


def student_size(student: TorchController) -> int | None:
    """What DistillConfig.hidden means for this student: GRU units, TCN channels, LRU readout width."""
    name = {"gru": "hidden", "tcn": "channels", "lru": "width"}.get(student.kind)
    return None if name is None else getattr(student, name)


def fit_loss(actions: torch.Tensor, labels: torch.Tensor, smooth: float) -> torch.Tensor:
    """Mean squared action error plus `smooth` times that of the tick-to-tick increments.

    The plant answers the *change* of the screened current, so a student whose error is a
    high-frequency jitter around the teacher's action (what plain MSE leaves: most of its error
    power lies above 200 Hz, bench/results/observer.md) spoils the spill far more than its
    rms says; weighting the increments fits what the intensity sees.
    """
    err = actions - labels
    loss = err.square().mean()
    if smooth > 0 and err.shape[-1] > 1:
        loss = loss + smooth * err.diff(dim=-1).square().mean()
    return loss


def response_loss(
    actions: torch.Tensor, labels: torch.Tensor, kernel: torch.Tensor, mse_weight: float
) -> torch.Tensor:
    """Mean square of the intensity error the action error causes, plus mse_weight x the plain one.

    `kernel` is the spill model's impulse response h (`training.response.action_response`):
    to first order the action error err adds (h * err)_k to sample k, so this is the intensity
    variance the student adds (bench/results/observer.md: a white 0.1 A error costs the observer
    0.027 SDF, which h predicts). h sums to about zero, so a constant offset costs nothing in it;
    the small plain term keeps the student from drifting.
    """
    err = (actions - labels).unsqueeze(1)  # (B, 1, T)
    h = kernel.to(err).flip(0).view(1, 1, -1)
    seen = nn.functional.conv1d(nn.functional.pad(err, (h.shape[-1] - 1, 0)), h)
    return seen.square().mean() + mse_weight * err.square().mean()


@torch.no_grad()
def shadow_rollout(
    student: TorchController, teacher: HarmonicObserver | ObserverResidual, spills: SpillBatch, beta: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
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
        student.take_applied(applied)  # its previous-action input is what was applied
        errors.append(s - 1.0)
        labels.append(label)
    return torch.stack(errors, 1), torch.stack(prev, 1), torch.stack(labels, 1)


def sequence_actions(student: TorchController, errors: torch.Tensor, prev: torch.Tensor) -> torch.Tensor:
    """The student's actions over whole recorded sequences (B, T), before the output limiter."""
    if isinstance(student, TCNController):
        return tcn_sequence_actions(student, errors, prev)
    if isinstance(student, GRUController):
        return gru_sequence_actions(student, errors, prev)
    if isinstance(student, LRUController):
        return student.sequence_actions(errors, prev)
    raise TypeError(f"no sequence form for a {student.kind} student")


def tcn_sequence_actions(student: TCNController, errors: torch.Tensor, prev: torch.Tensor) -> torch.Tensor:
    """The TCN over whole sequences: each layer a causal (left zero-padded) dilated convolution,
    which is what its line buffers compute one sample at a time (a feedback TCN also reads the
    previous applied actions `prev`)."""
    x = torch.stack([errors, prev], 1) if student.feedback else errors.unsqueeze(1)  # (B, C_in, T)
    last = len(student.convs) - 1
    for i, (conv, d) in enumerate(zip(student.convs, student.dilations, strict=True)):
        x = conv(nn.functional.pad(x, ((student.kernel_size - 1) * d, 0)))
        if i < last:
            x = torch.relu(x)
    return student.head(torch.relu(x).transpose(1, 2)).squeeze(-1)


def gru_sequence_actions(student: GRUController, errors: torch.Tensor, prev: torch.Tensor) -> torch.Tensor:
    """The GRU's actions over whole recorded sequences (B, T), in one fused GRU call.

    The same computation as T calls of `GRUController.step_error` with these inputs (the cell's
    own parameters through `gru_kernel.gru_sequence`: GRUCell's equations and gate order, the
    C++ kernel on the CPU).
    The two bias-free embeddings and the cell's input weights are folded into one (3H, 2) matrix
    first (the same linear map, equal to float rounding): two thirds fewer multiplications.
    """
    cell, hid = student.cell, student.hidden
    w_in = torch.cat(
        [
            cell.weight_ih[:, :hid] @ student.embed_error.weight,
            cell.weight_ih[:, hid:] @ student.embed_action.weight,
        ],
        1,
    )  # (3H, 2)
    x = torch.stack([student.clamp_error(errors), prev], -1)  # (B, T, 2)
    out = gru_sequence(x, w_in, cell.weight_hh, cell.bias_ih, cell.bias_hh)
    return student.head(out).squeeze(-1)


def distill(
    cfg: DistillConfig,
    spill_config: SpillConfig | None = None,
    *,
    device: str | torch.device = "cpu",
    progress: bool = True,
    start: TorchController | None = None,
) -> TrainResult:
    """DAgger from the observer `cfg.teacher` into a GRU-H, TCN or LRU; the best validated student.

    `start`: a student of cfg's kind and size to begin from (a copy is trained) instead of a fresh
    one: an earlier distillation, or a GRU built from an LRU (`training.lru_to_gru`).
    """
    from spill_hls.artifact import load_model_with_payload

    tune_threads()
    device = torch.device(device)
    gen = seed_everything(cfg.seed)
    teacher = load_model_with_payload(cfg.teacher)[0].eval()
    if not isinstance(teacher, TEACHERS):
        raise ValueError(f"the teacher must be an observer model, {cfg.teacher} is a {teacher.kind}")
    if start is not None:
        size = student_size(start)
        if start.kind != cfg.kind or size != cfg.hidden:
            raise ValueError(
                f"the start is a {start.kind} of size {size}, not a {cfg.kind} of size {cfg.hidden}"
            )
        start.detach_state()  # a start that last ran with autograd holds non-leaf state: no deepcopy
        student = copy.deepcopy(start).to(device)
    else:
        student = make_student(cfg).to(device)
    if start is None:
        with torch.no_grad():  # the action (std ~3 A, up to 16) would saturate the gates at init
            if isinstance(student, GRUController):
                student.embed_action.weight.mul_(cfg.action_init_scale)
            elif isinstance(student, TCNController) and student.feedback:
                student.conv_layers()[0].weight[:, 1].mul_(cfg.action_init_scale)
    kernel = None
    if cfg.loss == "response":
        kernel = action_response(teacher, spill_config, lags=cfg.response_lags, device=device)

    def loss_of(actions: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
        if kernel is None:
            return fit_loss(actions, labels, cfg.smooth)
        return response_loss(actions, labels, kernel, cfg.mse_weight)

    seeds = training_seeds(cfg.train_spills)
    val_seeds = validation_seeds(cfg.val_spills)
    nominal = spill_config or SpillConfig()
    machines = [nominal] if cfg.randomize.empty else cfg.randomize.draw(nominal)
    if not cfg.randomize.empty:
        if cfg.train_spills < len(machines):
            raise ValueError(f"{cfg.train_spills} training spills cannot go to {len(machines)} machines")
        observer = teacher if isinstance(teacher, HarmonicObserver) else teacher.observer
        observer.strict = False  # the randomised machines differ from its model on purpose
    groups = [
        draw(part.tolist(), m, device=device)
        for part, m in zip(np.array_split(np.asarray(seeds), len(machines)), machines, strict=True)
    ]
    per_machine = max(1, cfg.spills_per_round // len(machines))
    opt = torch.optim.Adam(student.parameters(), lr=cfg.lr)
    data: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = []
    history: list[dict[str, float]] = []
    best_sdf, best_state = -math.inf, None
    began, cursor = time.perf_counter(), 0
    bar = tqdm(total=cfg.rounds, desc=f"distil {cfg.kind}{cfg.hidden}", disable=not progress, leave=False)
    for rnd in range(cfg.rounds):
        beta = cfg.beta * 0.5**rnd if rnd < cfg.rounds - 1 else 0.0
        for spills in groups:  # one group of training spills per machine (one without --randomize)
            idx = [(cursor + i) % spills.size for i in range(min(per_machine, spills.size))]
            data.append(shadow_rollout(student.eval(), teacher, subset(spills, idx), beta))
        cursor += per_machine
        errors, prev, labels = (torch.cat(t) for t in zip(*data, strict=True))
        student.train()
        for _ in range(cfg.epochs):
            for piece in torch.randperm(errors.shape[0], generator=gen).split(cfg.batch):
                noisy = prev[piece] + cfg.action_noise * torch.randn(prev[piece].shape, generator=gen)
                loss = loss_of(sequence_actions(student, errors[piece], noisy), labels[piece])
                opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(student.parameters(), 1.0)
                opt.step()
        for group in opt.param_groups:
            group["lr"] *= cfg.lr_decay
        val = float(per_spill_sdf(student, val_seeds, spill_config, device=device).mean())
        history.append(
            {
                "round": rnd + 1,
                "beta": beta,
                "fit_loss": float(loss.detach()),
                "samples": int(errors.shape[0]),
                "val_sdf": val,
            }
        )
        if val > best_sdf:
            best_sdf, best_state = val, copy.deepcopy(student.state_dict())
        bar.set_postfix(loss=f"{float(loss.detach()):.3f}", val_sdf=f"{val:.4f}")
        bar.update(1)
    bar.close()
    if best_state is not None:
        student.load_state_dict(best_state)
    wall = time.perf_counter() - began
    prov = {
        "method": f"{cfg.kind}-distill",
        "training": asdict(cfg),
        "train_spills": cfg.train_spills,
        "training_seeds": [seeds[0], seeds[-1] + 1],
        "teacher": cfg.teacher,
        "start": None if start is None else start.summary(),
        "machines": [] if cfg.randomize.empty else [changed_fields(m, nominal) for m in machines],
        "loss": (
            "mean square of the intensity error the action error causes (the model's impulse response"
            " `response`) + mse_weight x the squared action error (DAgger)"
            if kernel is not None
            else "mean squared difference to the teacher's action + smooth x that of its increments (DAgger)"
        ),
        "response": None if kernel is None else [round(float(v), 6) for v in kernel],
        "validation_seeds": [val_seeds[0], val_seeds[-1] + 1],
        "validation_spills": cfg.val_spills,
        "validation_sdf": best_sdf,
        "rounds": history,
        "wall_s": round(wall, 2),
        "device": str(device),
    }
    return TrainResult(student.cpu().eval(), prov, wall, history)
