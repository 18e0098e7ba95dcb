"""Evaluation: per-spill SDF of a controller on a spill set, beside the open loop and the oracle.

Runs in chunks under torch.no_grad(); every run goes through spill_hls.loop.run_loop.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

from spill_hls.controllers import Controller
from spill_hls.controllers.baselines import OpenLoop, Oracle
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig, summarize
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.training.spills import chunks, draw, subset

EVAL_CHUNK = 1000


@dataclass
class Evaluation:
    """Per-spill SDFs (CPU, float64) of a controller and of the open loop on the same spills."""

    seeds: list[int]
    sdf: torch.Tensor
    open_loop_sdf: torch.Tensor

    def summary(self) -> dict[str, float | int]:
        mean, std = summarize(self.sdf)
        ol_mean, ol_std = summarize(self.open_loop_sdf)
        return {
            "spills": len(self.seeds),
            "sdf_mean": mean,
            "sdf_std": std,
            "open_loop_sdf_mean": ol_mean,
            "open_loop_sdf_std": ol_std,
        }


def per_spill_sdf(
    controller: Controller,
    seeds: Sequence[int],
    config: SpillConfig | None = None,
    *,
    device: str | torch.device = "cpu",
    chunk: int = EVAL_CHUNK,
) -> torch.Tensor:
    """SDF of each spill of `seeds` under `controller` (no gradients), (len(seeds),) float64."""
    return batch_sdf(controller, draw(seeds, config, device=device), chunk=chunk)


def batch_sdf(controller: Controller, spills: SpillBatch, *, chunk: int = EVAL_CHUNK) -> torch.Tensor:
    """SDF of each spill of an already drawn batch under `controller` (no gradients), float64."""
    device = spills.device
    if isinstance(controller, torch.nn.Module):
        controller = controller.to(device)
        was_training = controller.training
        controller.eval()
    out = []
    with torch.no_grad():
        for piece in chunks(spills.size, chunk):
            out.append(run_loop(controller, subset(spills, piece)).sdf.to("cpu", torch.float64))
    if isinstance(controller, torch.nn.Module) and was_training:
        controller.train()
    return torch.cat(out)


def evaluate(
    controller: Controller,
    n_spills: int = 1000,
    config: SpillConfig | None = None,
    *,
    device: str | torch.device = "cpu",
) -> Evaluation:
    """The controller and the open loop on the first n spills of the fixed evaluation set."""
    seeds = evaluation_seeds(n_spills)
    return Evaluation(
        seeds,
        per_spill_sdf(controller, seeds, config, device=device),
        per_spill_sdf(OpenLoop(), seeds, config, device=device),
    )


def oracle_sdf(
    seeds: Sequence[int], config: SpillConfig | None = None, clip: float | None = None
) -> torch.Tensor:
    """The oracle's per-spill SDF (knows its spill's future disturbance): the practical limit."""
    return per_spill_sdf(Oracle(clip=clip), seeds, config)
