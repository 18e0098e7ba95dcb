"""Tuning the harmonic observer: its E_0 prior fitted on training spills, then a coordinate search.

The observer has a dozen constants and no weights; its loop is not worth differentiating (gates
and the likelihood mixing are discrete), so each constant in turn is scaled by a few factors and
the change kept when the mean SDF over the training spills rises. The best constants are then
scored on the validation spills, like every other trainer's result.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import torch

from spill_hls.controllers import HarmonicObserver, ObserverParams
from spill_hls.sim import SpillConfig, SpillModel
from spill_hls.sim.sets import training_seeds, validation_seeds
from spill_hls.training.common import TrainResult, tune_threads
from spill_hls.training.evaluate import batch_sdf, per_spill_sdf
from spill_hls.training.spills import draw

#: What the search scales, in this order; the frequency bank's size stays as configured.
SEARCHED = ("release_std", "gate", "noise_scale", "noise_floor", "drift", "bias_std",
            "bias_drift", "nowcast", "bank_span")


@dataclass(frozen=True)
class ObserverTuneConfig:
    """How `spill-hls train observer` tunes (recorded in the model's provenance)."""

    train_spills: int = 300
    rounds: int = 2                          #: passes over SEARCHED
    factors: tuple[float, ...] = (0.6, 0.8, 1.25, 1.6)
    val_spills: int = 200
    clip: float | None = None
    start: ObserverParams = ObserverParams()

    def __post_init__(self) -> None:
        if not 1 <= self.rounds <= 20:
            raise ValueError(f"rounds must be in [1, 20], got {self.rounds}")
        if not self.factors or any(not f > 0 for f in self.factors):
            raise ValueError("factors must be positive numbers")


def initial_e_prior(seeds: list[int], config: SpillConfig) -> tuple[float, float]:
    """Mean and std of E_0 (beam outside the separatrix at the start) over training spills."""
    spills = draw(seeds, config, dtype=torch.float64)
    e0 = SpillModel.for_spills(spills).initial_state(spills).e[0]
    return float(e0.mean()), max(float(e0.std()), 1e-4) if e0.numel() > 1 else 0.01


def coordinate_search(score: Callable[[ObserverParams], float], start: ObserverParams, *,
                      names: tuple[str, ...] = SEARCHED, factors: tuple[float, ...] = (0.5, 2.0),
                      rounds: int = 1, log: Callable[[str], None] | None = None
                      ) -> tuple[ObserverParams, float, list[dict[str, float]]]:
    """Scale one constant at a time by each factor, keep what raises the score; repeat."""
    best, best_score = start, score(start)
    history = [{"trial": 0, "score": best_score}]
    for _ in range(rounds):
        improved = False
        for name in names:
            base = getattr(best, name)
            for factor in factors:
                try:
                    cand = best.replace(**{name: base * factor})
                except ValueError:           # outside the constant's range: not a candidate
                    continue
                value = score(cand)
                history.append({"trial": len(history), "score": value, name: base * factor})
                if value > best_score + 1e-5:
                    best, best_score, improved = cand, value, True
                    if log:
                        log(f"{name} = {base * factor:.4g}: {value:.4f}")
        if not improved:
            break
    return best, best_score, history


def train_observer(cfg: ObserverTuneConfig, spill_config: SpillConfig | None = None, *,
                   device: str | torch.device = "cpu", progress: bool = True) -> TrainResult:
    """Tune a HarmonicObserver for `spill_config` on training spills; scored on validation."""
    tune_threads()
    spill_config = spill_config or SpillConfig()
    start = time.perf_counter()
    seeds = training_seeds(cfg.train_spills)
    mean, std = initial_e_prior(seeds, spill_config)
    first = cfg.start.replace(e0_mean=mean, e0_std=std)
    train = draw(seeds, spill_config, device=device)

    def score(params: ObserverParams) -> float:
        obs = HarmonicObserver(spill_config, params, clip=cfg.clip)
        return float(batch_sdf(obs, train).mean())

    log = (lambda line: print(f"  {line}", flush=True)) if progress else None
    best, train_sdf, history = coordinate_search(score, first, factors=cfg.factors,
                                                 rounds=cfg.rounds, log=log)
    controller = HarmonicObserver(spill_config, best, clip=cfg.clip)
    val_seeds = validation_seeds(cfg.val_spills)
    val = float(per_spill_sdf(controller, val_seeds, spill_config, device=device).mean())
    wall = time.perf_counter() - start
    prov = {
        "method": "observer", "training": {**asdict(cfg), "start": asdict(cfg.start)},
        "training_seeds": [seeds[0], seeds[-1] + 1], "train_spills": cfg.train_spills,
        "loss": "highest mean SDF over the training spills (coordinate search)",
        "e0_prior": {"mean": mean, "std": std}, "train_sdf": train_sdf, "trials": len(history),
        "validation_seeds": [val_seeds[0], val_seeds[-1] + 1], "validation_spills": cfg.val_spills,
        "validation_sdf": val, "wall_s": round(wall, 2), "device": str(device),
    }
    return TrainResult(controller, prov, wall, history)
