"""How much SDF an action error costs, and at which frequencies: why distillation fits the
intensity error (training.distill.response_loss) instead of the action error.

1. The model's impulse response h from action to intensity (training.response.action_response)
   along builtin:observer's loop, and its gain at a few frequencies.
2. builtin:observer with noise added to its applied action (it replays what was applied, as a
   student's teacher does): white, and AR(1) with correlation alpha per tick, each at a few rms.
3. The sum(h^2) prediction of the white-noise cost: 1 / (1 / SDF_0 + rms^2 sum(h^2)).

    python bench/bench_action_sensitivity.py --spills 200
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from datetime import date

import torch

from spill_hls.artifact import load_model_with_payload
from spill_hls.controllers.base import limit_action
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.training.response import action_response
from spill_hls.training.spills import draw


class NoisyObserver:
    """builtin:observer whose applied action carries AR(1) noise of `rms` (correlation `alpha`
    per tick); it replays what was applied, as a student's teacher does."""

    def __init__(self, rms: float, alpha: float, seed: int = 1) -> None:
        self.obs = load_model_with_payload("builtin:observer")[0]
        self.rms, self.alpha, self.seed = rms, alpha, seed

    def reset(self, spills: SpillBatch) -> None:
        self.obs.reset(spills)
        self.gen = torch.Generator().manual_seed(self.seed)
        self.noise = torch.zeros(spills.size)

    def step(self, s: torch.Tensor) -> torch.Tensor:
        white = torch.randn(s.shape[0], generator=self.gen)
        self.noise = self.alpha * self.noise + self.rms * math.sqrt(1 - self.alpha**2) * white
        a = limit_action(self.obs.propose(s).float() + self.noise, self.obs.clip)
        self.obs.commit(a)
        return a


def noisy_observer_sdf(spills: SpillBatch, rms: float, alpha: float) -> float:
    """Mean SDF of the noisy observer in the project's loop."""
    with torch.no_grad():
        return float(run_loop(NoisyObserver(rms, alpha), spills).sdf.mean())


def gain(h: torch.Tensor, f_hz: float, dt: float) -> float:
    w = 2 * math.pi * f_hz * dt
    return abs(sum(float(v) * complex(math.cos(w * j), -math.sin(w * j)) for j, v in enumerate(h)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spills", type=int, default=200, help="evaluation spills (200)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    obs = load_model_with_payload("builtin:observer")[0]
    h = action_response(obs)
    dt = obs.config.dt
    print(f"# Action-error sensitivity ({date.today()}, {platform.machine()}, torch {torch.__version__})\n")
    print("impulse response h[j] = ds_k / da_{k-1-j} (per A), j = 0..7:")
    print("  " + ", ".join(f"{float(v):.3f}" for v in h[:8]) + f"; sum {float(h.sum()):.3f}")
    freqs = (10, 60, 180, 360, 720, 1500, 3000, 5000)
    print("| f (Hz) | " + " | ".join(f"{f:g}" for f in freqs) + " |")
    print("|---" * (len(freqs) + 1) + "|")
    print("| gain | " + " | ".join(f"{gain(h, f, dt):.2f}" for f in freqs) + " |")
    spills = draw(evaluation_seeds(args.spills))
    clean = noisy_observer_sdf(spills, 0.0, 0.0)
    h2 = float(h.square().sum())
    print(f"\nbuiltin:observer on {args.spills} evaluation spills, clean: {clean:.4f}\n")
    print("| rms (A) | white | alpha 0.9 | alpha 0.99 | white, predicted by sum(h^2) |")
    print("|---|---|---|---|---|")
    for rms in (0.1, 0.3, 0.7):
        row = [noisy_observer_sdf(spills, rms, alpha) for alpha in (0.0, 0.9, 0.99)]
        pred = 1.0 / (1.0 / clean + rms**2 * h2)
        print(f"| {rms:g} | " + " | ".join(f"{v:.4f}" for v in row) + f" | {pred:.4f} |")
    print(f"\nwall {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
