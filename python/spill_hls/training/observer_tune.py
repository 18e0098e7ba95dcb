"""Tuning the harmonic observer: its E_0 prior fitted on training spills, then a coordinate search.

The observer has a dozen constants and no weights; its loop is not worth differentiating (gates
and the likelihood mixing are discrete), so each constant in turn is scaled by a few factors and
the change kept when the mean SDF over the training spills rises. The best constants are then
scored on the validation spills, like every other trainer's result.

Domain randomisation (`Randomization`): instead of one machine, the training spills are split
among a few SpillConfigs drawn from a distribution around the nominal one (latency, screening,
slow transit, ripple...), each group simulated on its own machine while the observer keeps
assuming the nominal one; the search maximises the mean SDF over all of them. The distribution
and the configurations drawn are recorded in the provenance.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import torch

from spill_hls.controllers import HarmonicObserver, ObserverParams
from spill_hls.controllers.observer import ObserverHypotheses
from spill_hls.sim import SpillConfig, SpillModel
from spill_hls.sim.sets import training_seeds, validation_seeds
from spill_hls.training.common import TrainResult, tune_threads
from spill_hls.training.evaluate import batch_sdf, per_spill_sdf
from spill_hls.training.spills import draw

#: What the search scales, in this order; the frequency bank's size stays as configured.
SEARCHED = (
    "action_gain",
    "release_std",
    "gate",
    "noise_scale",
    "noise_floor",
    "drift",
    "bias_std",
    "bias_drift",
    "nowcast",
    "bank_span",
)


#: SpillConfig fields a randomisation may vary: the machine parameters the observer assumes.
RANDOMIZABLE = ("latency", "f_screen", "slow_fraction", "slow_mean", "ripple_amp", "i_span", "mains_freq")


@dataclass(frozen=True)
class Randomization:
    """A distribution of SpillConfigs around a nominal one, and how many are drawn from it.

    `factors`: field -> (lo, hi), the field is the nominal value times U(lo, hi);
    `choices`: field -> values, the field takes one of them (absolute values, e.g. latency 2 or 3),
    drawn in turn so that every value is used equally often. mains_freq moves every harmonic with it.
    `line`: (lo, hi) Hz, half the machines (2, 3, 6, 7, ...) get one ripple line the nominal one
    lacks, at a frequency U(lo, hi) and the amplitude of the ripple law there (an unmodelled line).
    """

    factors: tuple[tuple[str, tuple[float, float]], ...] = ()
    choices: tuple[tuple[str, tuple[float, ...]], ...] = ()
    configs: int = 8  #: machines drawn; the training spills are split among them
    seed: int = 0
    line: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "factors", tuple((str(k), tuple(v)) for k, v in self.factors))
        object.__setattr__(self, "choices", tuple((str(k), tuple(v)) for k, v in self.choices))
        names = [k for k, _ in self.factors] + [k for k, _ in self.choices]
        for name in names:
            if name not in RANDOMIZABLE:
                raise ValueError(f"cannot randomise {name!r} (one of: {', '.join(RANDOMIZABLE)})")
        if len(set(names)) != len(names):
            raise ValueError("a field is randomised twice")
        for name, (lo, hi) in self.factors:
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi <= 10.0):
                raise ValueError(f"{name}: factors must satisfy 0 < lo <= hi <= 10, got {lo}:{hi}")
        for name, values in self.choices:
            if not values or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
                raise ValueError(f"{name}: choices must be finite numbers")
        if not 1 <= self.configs <= 256:
            raise ValueError(f"configs must be in [1, 256], got {self.configs}")
        if self.line is not None:
            lo, hi = (float(v) for v in self.line)
            if not (math.isfinite(lo) and math.isfinite(hi) and 1.0 <= lo <= hi <= 5000.0):
                raise ValueError(f"line: frequencies must satisfy 1 <= lo <= hi <= 5000 Hz, got {lo}:{hi}")
            object.__setattr__(self, "line", (lo, hi))

    @property
    def empty(self) -> bool:
        return not self.factors and not self.choices and self.line is None

    def check(self, nominal: SpillConfig) -> None:
        """Raise ValueError unless every machine `draw` can make from `nominal` is a valid
        SpillConfig: each choice, and both ends of each factor's range, on its own."""
        for name, (lo, hi) in self.factors:
            for f in (lo, hi):
                _set(nominal, name, getattr(nominal, name) * f)
        for name, values in self.choices:
            for v in values:
                _set(nominal, name, v)
        self.draw(nominal)

    def draw(self, nominal: SpillConfig) -> list[SpillConfig]:
        """The `configs` machines (valid SpillConfigs), the same for the same seed."""
        rng = np.random.default_rng(self.seed)
        out = []
        for i in range(self.configs):
            cfg = nominal
            for name, (lo, hi) in self.factors:
                cfg = _set(cfg, name, getattr(nominal, name) * float(rng.uniform(lo, hi)))
            for name, values in self.choices:
                cfg = _set(cfg, name, values[(i + self.seed) % len(values)])
            if self.line is not None:
                f = float(rng.uniform(*self.line))  # drawn for every machine, whether it gets it or not
                if (i // 2) % 2 == 1:  # machines 2, 3, 6, 7, ...: not in step with a choice of two
                    cfg = replace(cfg, harmonics=tuple(sorted((*cfg.harmonics, round(f, 3)))))
            out.append(cfg)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "factors": {k: list(v) for k, v in self.factors},
            "choices": {k: list(v) for k, v in self.choices},
            "configs": self.configs,
            "seed": self.seed,
            "line": None if self.line is None else list(self.line),
        }


def _set(cfg: SpillConfig, name: str, value: float) -> SpillConfig:
    if name == "latency":
        return replace(cfg, latency=int(round(value)))
    if name == "slow_fraction":
        return replace(cfg, slow_fraction=min(1.0, value))
    if name == "mains_freq":
        ratio = value / cfg.mains_freq
        return replace(cfg, mains_freq=value, harmonics=tuple(f * ratio for f in cfg.harmonics))
    changes: dict[str, Any] = {name: value}
    return replace(cfg, **changes)


def changed_fields(cfg: SpillConfig, nominal: SpillConfig) -> dict[str, Any]:
    """The randomisable fields in which machine `cfg` differs from `nominal` (for provenance)."""
    return {
        f: getattr(cfg, f) for f in (*RANDOMIZABLE, "harmonics") if getattr(cfg, f) != getattr(nominal, f)
    }


@dataclass(frozen=True)
class ObserverTuneConfig:
    """How `spill-hls train observer` tunes (recorded in the model's provenance)."""

    train_spills: int = 300
    rounds: int = 2  #: passes over SEARCHED
    factors: tuple[float, ...] = (0.6, 0.8, 1.25, 1.6)
    val_spills: int = 200
    clip: float | None = None
    start: ObserverParams = ObserverParams()
    #: the observer's hypothesis sets (the self-calibrating observer); default: the fixed one
    hypotheses: ObserverHypotheses = field(default_factory=ObserverHypotheses)
    #: tune over this distribution of machines instead of the nominal one (domain randomisation)
    randomize: Randomization = field(default_factory=Randomization)
    #: replace the start's E_0 prior by the training spills' (off when starting from a model)
    e0_from_spills: bool = True

    def __post_init__(self) -> None:
        if not 0 <= self.rounds <= 20:
            raise ValueError(f"rounds must be in [0, 20] (0: keep the start's constants), got {self.rounds}")
        if not self.factors or any(not f > 0 for f in self.factors):
            raise ValueError("factors must be positive numbers")
        if self.train_spills < self.randomize.configs and not self.randomize.empty:
            raise ValueError(
                f"{self.train_spills} training spills cannot be split among {self.randomize.configs} machines"
            )


def initial_e_prior(seeds: list[int], config: SpillConfig) -> tuple[float, float]:
    """Mean and std of E_0 (beam outside the separatrix at the start) over training spills."""
    spills = draw(seeds, config, dtype=torch.float64)
    e0 = SpillModel.for_spills(spills).initial_state(spills).e[0]
    return float(e0.mean()), max(float(e0.std()), 1e-4) if e0.numel() > 1 else 0.01


#: Constants searched with their own factors: the action's gain is a shrinkage near 1 (0.97
#: gains 0.004 on 1000 training spills, bench/results/observer.md), which the coarse factors
#: (x0.6 ... x1.6) would step over.
FINE_FACTORS = {"action_gain": (0.96, 0.98, 1.02)}


def coordinate_search(
    score: Callable[[ObserverParams], float],
    start: ObserverParams,
    *,
    names: tuple[str, ...] = SEARCHED,
    factors: tuple[float, ...] = (0.5, 2.0),
    rounds: int = 1,
    log: Callable[[str], None] | None = None,
) -> tuple[ObserverParams, float, list[dict[str, float]]]:
    """Scale one constant at a time by each factor (FINE_FACTORS for those it names), keep what
    raises the score; repeat."""
    best, best_score = start, score(start)
    history = [{"trial": 0, "score": best_score}]
    for _ in range(rounds):
        improved = False
        for name in names:
            base = getattr(best, name)
            for factor in FINE_FACTORS.get(name, factors):
                try:
                    cand = best.replace(**{name: base * factor})
                except ValueError:  # outside the constant's range: not a candidate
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


def train_observer(
    cfg: ObserverTuneConfig,
    spill_config: SpillConfig | None = None,
    *,
    device: str | torch.device = "cpu",
    progress: bool = True,
) -> TrainResult:
    """Tune a HarmonicObserver for `spill_config` on training spills; scored on validation."""
    tune_threads()
    spill_config = spill_config or SpillConfig()
    start = time.perf_counter()
    seeds = training_seeds(cfg.train_spills)
    if cfg.e0_from_spills:
        mean, std = initial_e_prior(seeds, spill_config)
        first = cfg.start.replace(e0_mean=mean, e0_std=std)
    else:
        first = cfg.start
        mean, std = first.e0_mean, first.e0_std
    if cfg.randomize.empty:
        machines = [spill_config]
        groups = [draw(seeds, spill_config, device=device)]
    else:  # each machine its own share of the training seeds, simulated on it
        machines = cfg.randomize.draw(spill_config)
        per = np.array_split(np.asarray(seeds), len(machines))
        groups = [draw(part.tolist(), m, device=device) for part, m in zip(per, machines, strict=True)]

    def build(params: ObserverParams) -> HarmonicObserver:
        obs = HarmonicObserver(spill_config, params, clip=cfg.clip, hypotheses=cfg.hypotheses)
        obs.strict = cfg.randomize.empty  # the randomised machines differ on purpose
        return obs

    def score(params: ObserverParams) -> float:
        obs = build(params)
        sdf = torch.cat([batch_sdf(obs, group) for group in groups])
        return float(sdf.mean())

    log = (lambda line: print(f"  {line}", flush=True)) if progress else None
    best, train_sdf, history = coordinate_search(
        score, first, factors=cfg.factors, rounds=cfg.rounds, log=log
    )
    controller = HarmonicObserver(spill_config, best, clip=cfg.clip, hypotheses=cfg.hypotheses)
    val_seeds = validation_seeds(cfg.val_spills)
    val = float(per_spill_sdf(controller, val_seeds, spill_config, device=device).mean())
    wall = time.perf_counter() - start
    prov = {
        "method": "observer",
        "training": {
            **asdict(cfg),
            "start": asdict(cfg.start),
            "hypotheses": asdict(cfg.hypotheses),
            "randomize": cfg.randomize.to_dict(),
        },
        "machines": [changed_fields(m, spill_config) for m in machines] if not cfg.randomize.empty else [],
        "training_seeds": [seeds[0], seeds[-1] + 1],
        "train_spills": cfg.train_spills,
        "loss": "highest mean SDF over the training spills (coordinate search)",
        "e0_prior": {"mean": mean, "std": std},
        "train_sdf": train_sdf,
        "trials": len(history),
        "validation_seeds": [val_seeds[0], val_seeds[-1] + 1],
        "validation_spills": cfg.val_spills,
        "validation_sdf": val,
        "wall_s": round(wall, 2),
        "device": str(device),
    }
    return TrainResult(controller, prov, wall, history)
