"""Grid search of PID gains on the spill model, batched: every (triplet, spill) pair is one row.

The best triplet on the training spills is then evaluated on the 1000-spill evaluation set; this
is the PID+GS baseline of the paper (target 0.68 +- 0.03 with the model's default parameters).

    python bench/calibrate_pid.py [--train 100] [--chunk 40000] [--config 'slow_fraction=0.3']
"""

from __future__ import annotations

import argparse
import itertools
import json
import time

import torch

from spill_hls.controllers.pid import PIDController
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig, summarize
from spill_hls.sim.sets import evaluation_seeds, training_seeds

GP = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
GI = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.7, 1.0)
GD = (0.0, 0.5, 1.0, 2.0, 4.0)


def grid_sdf(
    cfg: SpillConfig, seeds: list[int], triplets: list[tuple[float, float, float]], chunk: int = 40_000
) -> torch.Tensor:
    """Mean SDF over `seeds` of each gain triplet, (len(triplets),)."""
    base = SpillBatch.draw(seeds, cfg)
    n = len(seeds)
    per = max(1, chunk // n)
    out = []
    for i in range(0, len(triplets), per):
        part = triplets[i : i + per]
        g = torch.tensor(part, dtype=torch.float32).repeat_interleave(n, 0)
        spills = SpillBatch(
            base.seeds * len(part), cfg, base.current.repeat(len(part), 1, 1), base.meas.repeat(len(part), 1)
        )
        with torch.no_grad():
            res = run_loop(PIDController(g[:, 0], g[:, 1], g[:, 2]), spills)
        out.append(res.sdf.reshape(len(part), n).mean(1))
    return torch.cat(out)


def evaluate(cfg: SpillConfig, gains: tuple[float, float, float], n: int = 1000) -> tuple[float, float]:
    spills = SpillBatch.draw(evaluation_seeds(n), cfg)
    with torch.no_grad():
        return summarize(run_loop(PIDController(*gains), spills).sdf)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--train", type=int, default=100, help="training spills per triplet")
    ap.add_argument("--chunk", type=int, default=40_000, help="rows per batched run")
    ap.add_argument("--config", default="", help="SpillConfig overrides, e.g. 'slow_fraction=0.3'")
    args = ap.parse_args()
    cfg = SpillConfig(**eval(f"dict({args.config})"))  # noqa: S307 - a bench script's own input
    triplets = list(itertools.product(GP, GI, GD))
    t0 = time.perf_counter()
    scores = grid_sdf(cfg, training_seeds(args.train), triplets, args.chunk)
    best = int(torch.argmax(scores))
    gains = triplets[best]
    mean, std = evaluate(cfg, gains)
    result = {
        "config_overrides": args.config,
        "train_spills": args.train,
        "grid": {"gp": GP, "gi": GI, "gd": GD},
        "best_gains": gains,
        "train_sdf": round(float(scores[best]), 4),
        "eval_sdf_mean": round(mean, 4),
        "eval_sdf_std": round(std, 4),
        "seconds": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
