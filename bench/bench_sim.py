"""Throughput of the spill model: spill-steps per second (one 0.1 ms cycle of one spill).

Batched at B = 1, 100, 1000, 10000 without and with gradient, beside the same model stepped one
spill at a time, plus the cost of drawing the disturbances and a training-sized forward+backward
(430 cycles, 32 spills, through a PID and a GRU controller).

    python bench/bench_sim.py [--threads N] [--quick]
"""

from __future__ import annotations

import argparse
import datetime
import platform
import time

import torch

from spill_hls.controllers import GRUController, PIDController
from spill_hls.controllers.baselines import OpenLoop
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig, SpillModel
from spill_hls.sim.sets import training_seeds


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def stepping(batch: int, grad: bool, repeat: int) -> float:
    """Seconds for one spill (all cycles) of `batch` spills, disturbances drawn beforehand."""
    cfg = SpillConfig()
    spills = SpillBatch.draw(training_seeds(batch), cfg)
    model = SpillModel.for_spills(spills)

    def once() -> None:
        if grad:
            actions = torch.zeros(batch, cfg.cycles, requires_grad=True)
            st = model.initial_state(spills)
            s = torch.stack([model.step(st, actions[:, k]) for k in range(cfg.cycles)], 1)
            s.square().mean().backward()
        else:
            with torch.no_grad():
                run_loop(OpenLoop(), spills, model)

    once()
    return best_of(once, repeat)


def one_at_a_time(n: int) -> float:
    """Seconds per spill when the same model runs each spill alone (batch 1, no grad)."""
    cfg = SpillConfig()
    spills = [SpillBatch.draw([s], cfg) for s in range(n)]
    model = SpillModel(cfg)
    with torch.no_grad():
        run_loop(OpenLoop(), spills[0], model)
        t0 = time.perf_counter()
        for sp in spills:
            run_loop(OpenLoop(), sp, model)
    return (time.perf_counter() - t0) / n


def train_step(controller: torch.nn.Module, batch: int = 32, repeat: int = 3) -> float:
    """Seconds per forward+backward of a 430-cycle run of `batch` spills through `controller`."""
    spills = SpillBatch.draw(training_seeds(batch), SpillConfig())
    model = SpillModel.for_spills(spills)
    opt = torch.optim.Adam(controller.parameters(), lr=1e-3)

    def once() -> None:
        opt.zero_grad()
        res = run_loop(controller, spills, model)
        (res.intensity - 1).abs().mean().backward()
        opt.step()

    once()
    return best_of(once, repeat)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads (default 1: on the shared 2-core machine, 2 threads thrash)",
    )
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    rep = 1 if args.quick else 3
    cfg = SpillConfig()
    cpu = platform.processor() or platform.machine()
    print(
        f"# bench_sim: {datetime.date.today()}, {platform.node()}, {cpu}, "
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, T={cfg.cycles}, M={cfg.substeps}"
    )
    single = one_at_a_time(20)
    single_rate = cfg.cycles / single
    print(
        f"one spill at a time (batch 1 per call, 20 spills): {single * 1e3:.1f} ms per spill, "
        f"{single_rate / 1e6:.3f} M spill-steps/s"
    )
    print(
        "| batch | no grad: s per run | M spill-steps/s | x one-at-a-time | with grad (fwd+bwd): "
        "s per run | M spill-steps/s | draw: s | no grad incl. draw: M spill-steps/s |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for b in (1, 100, 1000, 10_000):
        t_draw = best_of(lambda b=b: SpillBatch.draw(training_seeds(b), cfg), rep)
        t_ng = stepping(b, False, rep)
        t_g = stepping(b, True, 1 if b >= 10_000 else rep)
        steps = b * cfg.cycles
        print(
            f"| {b} | {t_ng:.4f} | {steps / t_ng / 1e6:.2f} | {steps / t_ng / single_rate:.0f} | "
            f"{t_g:.4f} | {steps / t_g / 1e6:.2f} | {t_draw:.4f} | "
            f"{steps / (t_ng + t_draw) / 1e6:.2f} |",
            flush=True,
        )
    pid = PIDController(0.0, 0.3, 0.0)
    gru = GRUController(hidden=64)
    print(
        f"training step (430 cycles, 32 spills, forward + backward + Adam): "
        f"PID {train_step(pid):.3f} s, GRU ({gru.parameter_count():,} params) "
        f"{train_step(gru):.3f} s; model alone (no controller) {stepping(32, True, rep):.3f} s"
    )


if __name__ == "__main__":
    main()
