"""Seconds per Adam step of closed-loop training (full BPTT over 430 cycles), and eval throughput.

    python bench/bench_training.py [--repeats 3] [-o bench/results/training_speed.md]

Measures each configuration at 1 and 2 intra-op threads; the median of `repeats` steps after one
warm-up step. Results go to a Markdown file with the machine and the date.
"""

from __future__ import annotations

import argparse
import datetime as dt
import platform
import statistics
import time
from pathlib import Path

import torch

from spill_hls.controllers import GRUController, PIDController, TCNController
from spill_hls.controllers.baselines import OpenLoop
from spill_hls.loop import run_loop
from spill_hls.sim.sets import evaluation_seeds, training_seeds
from spill_hls.training.losses import sl_loss
from spill_hls.training.spills import draw


def adam_step_seconds(make, batch: int, repeats: int) -> float:
    torch.manual_seed(0)
    ctrl = make()
    opt = torch.optim.Adam(ctrl.parameters(), lr=1e-3)
    spills = draw(training_seeds(batch))
    times = []
    for i in range(repeats + 1):
        t = time.perf_counter()
        loss = sl_loss(run_loop(ctrl, spills).intensity)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if i:
            times.append(time.perf_counter() - t)
    return statistics.median(times)


def eval_seconds(make, n: int) -> float:
    spills = draw(evaluation_seeds(n))
    ctrl = make()
    t = time.perf_counter()
    with torch.no_grad():
        run_loop(ctrl, spills)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("-o", "--output", default="bench/results/training_speed.md")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    makers = {
        "GRU H=16": lambda: GRUController(16),
        "GRU H=64": lambda: GRUController(64),
        "GRU H=128": lambda: GRUController(128),
        "TCN 16ch": lambda: TCNController(),
        "PID (GD)": lambda: PIDController(0.1, 0.3, 0.1),
    }
    cpu = platform.processor() or platform.machine()
    lines = [
        f"# Training speed ({dt.date.today()}, {platform.node()}, {cpu}, "
        f"torch {torch.__version__}, {torch.get_num_threads()} default threads)",
        "",
        "Seconds per Adam step (forward 430 cycles + full BPTT + Adam), median of "
        f"{args.repeats}; shared machine, so treat as indicative.",
        "",
        "| controller | threads | batch 32 | batch 128 | no-grad eval, 1000 spills |",
        "|---|---|---|---|---|",
    ]
    for threads in args.threads:
        torch.set_num_threads(threads)
        for name, make in makers.items():
            b32 = adam_step_seconds(make, 32, args.repeats)
            b128 = adam_step_seconds(make, 128, args.repeats)
            ev = eval_seconds(make, 1000)
            lines.append(f"| {name} | {threads} | {b32:.3f} | {b128:.3f} | {ev:.2f} |")
            print(lines[-1], flush=True)
            Path(args.output).write_text("\n".join(lines + ["", "(partial: run in progress)", ""]))
    torch.set_num_threads(1)
    lines += ["", f"Open loop, 1000 spills, no grad, 1 thread: {eval_seconds(OpenLoop, 1000):.2f} s", ""]
    Path(args.output).write_text("\n".join(lines))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
