"""PID by gradient descent: the paper's composite loss through the differentiable spill model.

L_total = w1 L_spill (mean tanh(|I_corr - 1| / C)) + w2 L_surrogate (mean log(1 + sigma^2))
+ w3 L_reg (|G - G_prev|, the change of the gains since the previous step); Adam on the three
gains, mini-batches of the training spills, the best validated gains kept.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import torch
from tqdm import tqdm

from spill_hls.controllers import PIDController
from spill_hls.loop import run_loop
from spill_hls.sim import SpillConfig
from spill_hls.sim.sets import training_seeds, validation_seeds
from spill_hls.training.common import TrainResult, seed_everything, tune_threads
from spill_hls.training.evaluate import per_spill_sdf
from spill_hls.training.losses import reg_loss, spill_loss, surrogate_loss
from spill_hls.training.spills import draw, subset


@dataclass(frozen=True)
class PIDGDConfig:
    """Hyperparameters of PID+GD (recorded in the model's provenance)."""

    train_spills: int = 100
    clip: float | None = None
    steps: int = 60
    batch: int = 32
    lr: float = 0.02
    w_spill: float = 1.0
    w_surrogate: float = 1.0
    w_reg: float = 0.1
    scale_c: float = 0.5  #: C in tanh(|I - 1| / C)
    init: tuple[float, float, float] = (0.1, 0.1, 0.0)
    seed: int = 0
    val_spills: int = 64
    val_every: int = 10


def train_pid_gd(
    cfg: PIDGDConfig,
    spill_config: SpillConfig | None = None,
    *,
    device: str | torch.device = "cpu",
    progress: bool = True,
) -> TrainResult:
    """Fit (Gp, Gi, Gd) by Adam on the composite loss; returns the best validated PID."""
    tune_threads()
    device = torch.device(device)
    gen = seed_everything(cfg.seed)
    pid = PIDController(*cfg.init, clip=cfg.clip).to(device)
    seeds = training_seeds(cfg.train_spills)
    val_seeds = validation_seeds(cfg.val_spills)
    train = draw(seeds, spill_config, device=device)
    params: list[torch.Tensor] = [pid.gp, pid.gi, pid.gd]
    opt = torch.optim.Adam(params, lr=cfg.lr)
    batch = min(cfg.batch, cfg.train_spills)
    prev = torch.cat([p.detach() for p in params])
    best_sdf, best_gains, history = -math.inf, prev.clone(), []
    start = time.perf_counter()
    bar = tqdm(total=cfg.steps, desc=f"pid-gd n={cfg.train_spills}", disable=not progress, leave=False)
    for step in range(1, cfg.steps + 1):
        idx = torch.randperm(cfg.train_spills, generator=gen)[:batch].tolist()
        res = run_loop(pid, subset(train, idx))
        gains = torch.cat(params)
        loss = (
            cfg.w_spill * spill_loss(res.intensity, cfg.scale_c)
            + cfg.w_surrogate * surrogate_loss(res.intensity)
            + cfg.w_reg * reg_loss(gains, prev)
        )
        prev = gains.detach().clone()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if all(p.grad is not None and torch.isfinite(p.grad).all() for p in params):
            opt.step()  # a non-finite gradient is skipped, not applied
        with torch.no_grad():  # gains stay negative feedback
            for p in params:
                p.clamp_(min=0.0)
        record = {"step": step, "loss": float(loss.detach())}
        if step % cfg.val_every == 0 or step == cfg.steps:
            val = float(per_spill_sdf(pid, val_seeds, spill_config, device=device).mean())
            record["val_sdf"] = val
            if val > best_sdf:
                best_sdf, best_gains = val, torch.cat([p.detach() for p in params]).clone()
        bar.set_postfix(loss=f"{record['loss']:.4f}", best=f"{best_sdf:.4f}")
        bar.update(1)
        history.append(record)
    bar.close()
    gp, gi, gd = (float(v) for v in best_gains.cpu())
    out = PIDController(gp, gi, gd, clip=cfg.clip)
    wall = time.perf_counter() - start
    prov = {
        "method": "pid-gd",
        "training": asdict(cfg),
        "training_seeds": [seeds[0], seeds[-1] + 1],
        "train_spills": cfg.train_spills,
        "loss": "w1 mean tanh(|I-1|/C) + w2 mean log(1+sigma^2) + w3 |G - G_prev|",
        "validation_seeds": [val_seeds[0], val_seeds[-1] + 1],
        "validation_spills": cfg.val_spills,
        "validation_sdf": best_sdf,
        "gains": {"gp": gp, "gi": gi, "gd": gd},
        "wall_s": round(wall, 2),
        "s_per_step": round(wall / cfg.steps, 3),
    }
    return TrainResult(out, prov, wall, history)
