"""What limits a causal controller on this spill model: the oracle, split and made late.

Runs fixed action sequences through the one loop on the evaluation spills: the oracle (knows
the whole future disturbance), a ripple-only oracle (knows the mains ripple exactly, not the
Ornstein-Uhlenbeck noise), and that ripple correction applied 1 and 2 ticks late. With --model,
also how closely a trained controller's actions follow the ripple-only oracle's, at the lag
that fits them best: a controller that tracks the ripple but late is limited by prediction.
Usage: python bench/control_ceiling.py [--spills 1000] [--model builtin:gru16 ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import torch

from spill_hls.artifact import load_model
from spill_hls.controllers.baselines import Replay, oracle_actions
from spill_hls.loop import run_loop
from spill_hls.sim import SpillConfig, summarize
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.training.spills import draw


def late(actions: torch.Tensor, ticks: int) -> torch.Tensor:
    out = torch.zeros_like(actions)
    out[:, ticks:] = actions[:, :-ticks]
    return out


def best_lag(actions: torch.Tensor, target: torch.Tensor, lags=range(-2, 6)) -> tuple[int, float]:
    """The shift (ticks the controller is late) minimising the rms action error, and that rms."""
    t = target.shape[1]
    best = (0, float("inf"))
    for lag in lags:
        a = actions[:, max(lag, 0) : t + min(lag, 0)]
        b = target[:, max(-lag, 0) : t - max(lag, 0)]
        rms = float((a - b).pow(2).mean().sqrt())
        best = min(best, (lag, rms), key=lambda x: x[1])
    return best


def linear_prediction_rms(actions: torch.Tensor, taps: int = 8) -> float:
    """Rms residual of the best linear predictor of a_k from a_{k-1..k-taps}, all spills pooled."""
    a = actions.double()[:, :-2]  # the last latency actions are zero
    x = torch.stack([a[:, taps - 1 - j : a.shape[1] - 1 - j] for j in range(taps)], -1)
    x, y = x.reshape(-1, taps), a[:, taps:].reshape(-1, 1)
    w = torch.linalg.lstsq(x, y).solution
    return float((y - x @ w).pow(2).mean().sqrt())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--spills", type=int, default=1000)
    ap.add_argument("--model", action="append", default=[], help="model.pt or builtin:NAME")
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    cfg = SpillConfig()
    seeds = evaluation_seeds(args.spills)
    spills = draw(seeds, cfg)
    quiet = draw(seeds, dataclasses.replace(cfg, ou_sigma=0.0))
    # Same seeds without the OU term: the ripple is drawn first, so only the noise may differ.
    noise = float((spills.current - quiet.current).std())
    if not 0.5 * cfg.ou_sigma < noise < 1.5 * cfg.ou_sigma:
        raise SystemExit(
            f"the ripple changed with ou_sigma (difference rms {noise:.3f} A, expected "
            f"~{cfg.ou_sigma} A): the draw order no longer separates ripple and noise"
        )
    ripple = oracle_actions(quiet)
    rows = [
        ("oracle (whole disturbance)", oracle_actions(spills)),
        ("ripple-only oracle (no OU noise knowledge)", ripple),
        ("ripple-only oracle, 1 tick late", late(ripple, 1)),
        ("ripple-only oracle, 2 ticks late", late(ripple, 2)),
    ]
    full = rows[0][1]
    print(
        f"{args.spills} evaluation spills; ripple-oracle action rms {float(ripple.std()):.3f} A; "
        f"an 8-tap linear predictor of the oracle's next action from its past ones leaves "
        f"{linear_prediction_rms(full):.3f} A rms\n"
    )
    target_rms = float(ripple.pow(2).mean().sqrt())
    print(
        "| controller | SDF | rms action error vs ripple oracle (A) | best lag (ticks late) | "
        "ripple-oracle variance explained at that lag |"
    )
    print("|---|---|---|---|---|")
    with torch.no_grad():
        for name, acts in rows:
            mean, std = summarize(run_loop(Replay(acts), spills).sdf)
            print(f"| {name} | {mean:.3f} ± {std:.3f} | | | |")
        for path in args.model:
            res = run_loop(load_model(path), spills)
            mean, std = summarize(res.sdf)
            lag0 = float((res.action - ripple).pow(2).mean().sqrt())
            lag, rms = best_lag(res.action, ripple)
            print(
                f"| {path} | {mean:.3f} ± {std:.3f} | {lag0:.3f} (at lag {lag}: {rms:.3f}) | "
                f"{lag} | {1 - (rms / target_rms) ** 2:.0%} |"
            )
    print(f"\n{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
