"""GRU+SL and TCN+SL: backpropagation through the closed loop with L_SL = mean |I_corr - 1|.

(SLConfig.loss="sdf" trains on 1 - mean SDF instead; the paper's L_SL stays the default.)

Adam on mini-batches of the training spills (drawn once), full backpropagation through all T
cycles of spill_hls.loop.run_loop, gradient-norm clipping, validation SDF on a separate seed
range every few steps, and the best validated weights kept (early stopping with patience).
Deterministic for a seed on CPU.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from spill_hls.controllers import (
    GRUController,
    HarmonicObserver,
    ObserverResidual,
    TCNController,
    TorchController,
)
from spill_hls.controllers.observer import lift_strict
from spill_hls.loop import run_loop
from spill_hls.sim import SpillConfig
from spill_hls.sim.sets import training_seeds, validation_seeds
from spill_hls.training.common import TrainResult, seed_everything, tune_threads
from spill_hls.training.evaluate import batch_sdf
from spill_hls.training.losses import sdf_loss, sl_loss
from spill_hls.training.observer_tune import Randomization, changed_fields
from spill_hls.training.spills import draw, subset


@dataclass(frozen=True)
class SLConfig:
    """Hyperparameters of supervised training (recorded in the model's provenance)."""

    kind: str = "gru"  #: gru or tcn
    hidden: int = 16  #: GRU hidden size (TCN: channels)
    train_spills: int = 100
    clip: float | None = None
    error_clip: tuple[float, float] | None = None  #: GRU: clamp of the error input (lo, hi)
    dilations: tuple[int, ...] | None = None  #: TCN: its layers' dilations (None: the paper's)
    epochs: int | None = None  #: passes over the training set; None: use `steps`
    steps: int = 300  #: Adam steps when epochs is None
    batch: int = 32
    lr: float = 1e-2
    grad_clip: float = 1.0
    seed: int = 0
    val_spills: int = 64
    val_every: int = 25  #: Adam steps between validations
    patience: int = 12  #: validations without improvement before stopping
    schedule: str = "constant"  #: learning rate: constant, or cosine (decay to lr/10)
    loss: str = "sl"  #: sl: the paper's L_SL; sdf: 1 - mean SDF (see LOSSES)
    base: str | None = None  #: observer-gru: the observer model it corrects (builtin:observer)
    init: str | None = None  #: a model of the same kind whose weights training starts from
    truncate: int | None = None  #: backpropagate at most this many cycles (None: all of them)
    #: train over a distribution of machines (domain randomisation): the training spills are split
    #: among them and each step's batch is one machine's; the validation spills are split likewise,
    #: so the kept weights are the best over the machines, not on the nominal one
    randomize: Randomization = field(default_factory=Randomization)

    def __post_init__(self) -> None:
        if self.loss not in LOSSES:
            raise ValueError(f"loss must be one of {sorted(LOSSES)}, got {self.loss!r}")
        if self.schedule not in ("constant", "cosine"):
            raise ValueError(f"schedule must be constant or cosine, got {self.schedule!r}")
        if self.truncate is not None and self.truncate < 1:
            raise ValueError(f"truncate must be >= 1 cycles or None, got {self.truncate}")

    def total_steps(self) -> int:
        per_epoch = math.ceil(self.train_spills / min(self.batch, self.train_spills))
        return self.epochs * per_epoch if self.epochs is not None else self.steps


#: Training losses on the closed-loop trace, by SLConfig.loss, with their provenance label.
#: bench/results/tables/README.md ("Training probe") measured sdf ahead of sl at equal budget.
LOSSES = {"sl": (sl_loss, "L_SL = mean |I_corr - 1|"), "sdf": (sdf_loss, "1 - mean SDF")}


def make_controller(
    kind: str,
    hidden: int,
    clip: float | None,
    base: str | None = None,
    error_clip: tuple[float, float] | None = None,
    dilations: tuple[int, ...] | None = None,
) -> TorchController:
    if kind == "observer-gru":
        from spill_hls.artifact import load_model_with_payload

        observer = load_model_with_payload(base or "builtin:observer")[0]
        if not isinstance(observer, HarmonicObserver):
            raise ValueError(f"--base must be an observer model, {base} is a {observer.kind}")
        return ObserverResidual(observer, hidden=hidden, clip=clip)
    if kind == "gru":
        return GRUController(hidden=hidden, clip=clip, error_clip=error_clip)
    if kind == "tcn":
        return TCNController(channels=hidden, dilations=dilations, clip=clip)
    raise ValueError(f"supervised training is for gru, tcn or observer-gru, not {kind!r}")


def _network(ctrl: TorchController) -> dict[str, Any]:
    """The hyperparameters that shape a controller's weights (an observer-gru's observer aside)."""
    hp = dict(ctrl.hyperparameters())
    hp.pop("observer", None)
    return hp


def train_supervised(
    cfg: SLConfig,
    spill_config: SpillConfig | None = None,
    *,
    device: str | torch.device = "cpu",
    progress: bool = True,
) -> TrainResult:
    """Train a GRU or TCN controller through the closed loop; returns the best validated one."""
    loss_fn, loss_label = LOSSES[cfg.loss]
    tune_threads()
    device = torch.device(device)
    gen = seed_everything(cfg.seed)
    ctrl = make_controller(cfg.kind, cfg.hidden, cfg.clip, cfg.base, cfg.error_clip, cfg.dilations).to(device)
    if cfg.init is not None:
        from spill_hls.artifact import load_model_with_payload

        start_from = load_model_with_payload(cfg.init)[0]
        if start_from.kind != ctrl.kind or _network(start_from) != _network(ctrl):
            raise ValueError(f"--init {cfg.init} is a {start_from.summary()}, not this {ctrl.kind}")
        # an observer-gru's residual may move to another observer (--base): only weights load
        ctrl.load_state_dict(start_from.state_dict())
    seeds = training_seeds(cfg.train_spills)
    val_seeds = validation_seeds(cfg.val_spills)
    nominal = spill_config or SpillConfig()
    machines = [nominal] if cfg.randomize.empty else cfg.randomize.draw(nominal)
    if len(machines) > cfg.train_spills:
        raise ValueError(f"{cfg.train_spills} training spills cannot go to {len(machines)} machines")
    if not cfg.randomize.empty:
        lift_strict(ctrl)  # the randomised machines differ from an observer's model on purpose
    groups = [
        draw(part.tolist(), m, device=device)
        for part, m in zip(np.array_split(np.asarray(seeds), len(machines)), machines, strict=True)
    ]
    val_groups = [
        draw(part.tolist(), m, device=device)
        for part, m in zip(np.array_split(np.asarray(val_seeds), len(machines)), machines, strict=True)
        if len(part)
    ]

    def validate() -> float:
        """Mean SDF over the validation spills (of every machine when randomised)."""
        return float(torch.cat([batch_sdf(ctrl, g) for g in val_groups]).mean())

    opt = torch.optim.Adam(ctrl.parameters(), lr=cfg.lr)
    batch = min(cfg.batch, cfg.train_spills)
    total = cfg.total_steps()
    sched = (
        torch.optim.lr_scheduler.CosineAnnealingLR(opt, total, eta_min=cfg.lr / 10)
        if cfg.schedule == "cosine"
        else None
    )
    history: list[dict[str, float]] = []
    best_sdf, best_state, best_step, stale = -math.inf, None, 0, 0
    orders: list[list[int]] = [[] for _ in groups]
    start = time.perf_counter()
    bar = tqdm(
        total=total, desc=f"{cfg.kind}{cfg.hidden} n={cfg.train_spills}", disable=not progress, leave=False
    )
    step = skipped = 0
    if cfg.init is not None:  # a fine-tune keeps its start unless a step validates better
        best_sdf, best_state = validate(), copy.deepcopy(ctrl.state_dict())
        history.append({"step": 0, "val_sdf": best_sdf})
    for step in range(1, total + 1):
        g = (step - 1) % len(groups)  # one machine's spills per step, in turn
        train, order, size = groups[g], orders[g], groups[g].size
        while len(order) < min(batch, size):
            order += torch.randperm(size, generator=gen).tolist()
        idx, orders[g] = order[: min(batch, size)], order[min(batch, size) :]
        ctrl.train()
        res = run_loop(ctrl, subset(train, idx), truncate=cfg.truncate)
        loss = loss_fn(res.intensity)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        norm = torch.nn.utils.clip_grad_norm_(ctrl.parameters(), cfg.grad_clip)
        if torch.isfinite(norm) and torch.isfinite(loss):
            opt.step()
        else:  # a non-finite gradient would poison the weights: skip it
            skipped += 1
        if sched is not None:
            sched.step()
        record = {"step": step, "loss": float(loss.detach())}
        if step % cfg.val_every == 0 or step == total:
            val = validate()
            record["val_sdf"] = val
            if val > best_sdf:
                best_sdf, best_step, stale = val, step, 0
                best_state = copy.deepcopy(ctrl.state_dict())
            else:
                stale += 1
            bar.set_postfix(loss=f"{record['loss']:.4f}", val_sdf=f"{val:.4f}", best=f"{best_sdf:.4f}")
        else:
            bar.set_postfix(loss=f"{record['loss']:.4f}", best=f"{best_sdf:.4f}")
        history.append(record)
        bar.update(1)
        if stale >= cfg.patience:
            break
    bar.close()
    if best_state is not None:
        ctrl.load_state_dict(best_state)
    wall = time.perf_counter() - start
    prov = {
        "method": f"{cfg.kind}-sl",
        "training": asdict(cfg),
        "training_seeds": [seeds[0], seeds[-1] + 1],
        "train_spills": cfg.train_spills,
        "loss": loss_label,
        "validation_seeds": [val_seeds[0], val_seeds[-1] + 1],
        "validation_spills": cfg.val_spills,
        "validation_sdf": best_sdf,
        "machines": [] if cfg.randomize.empty else [changed_fields(m, nominal) for m in machines],
        "best_step": best_step,
        "steps_run": step,
        "wall_s": round(wall, 2),
        "device": str(device),
        "s_per_step": round(wall / max(step, 1), 3),
        "skipped_nonfinite_steps": skipped,
    }
    return TrainResult(ctrl.cpu().eval(), prov, wall, history)
