"""A training step through the closed loop against the teacher-forced step of distillation,
side by side in one run at the same batch, for GRUs and the TCN.

    python bench/bench_distill_speed.py [--batch 256] [--hidden 16 64] [--repeats 3]

Loop step: run_loop over 430 cycles (spill model + controller per cycle), 1 - SDF, full BPTT,
Adam, one torch thread (its best: more threads slow its small ops down). Teacher-forced step:
`spill_hls.training.distill.sequence_actions` over the recorded 430-tick sequences, the
distillation's fit loss, Adam. For the GRU three ways: torch.nn.GRU (ATen's CPU GRU, one torch
thread; SPILL_HLS_GRU_KERNEL=0), and the C++ sequence kernel (training.gru_kernel) with 1 and
with `--threads` threads. TCN: one causal convolution per layer. Also the cost of one DAgger
rollout (teacher and student in the loop, no gradient), which a round pays once for many
fitting steps. Median of `repeats` after a warm-up.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable
from datetime import date

import torch

from spill_hls.controllers import GRUController, HarmonicObserver, TCNController
from spill_hls.controllers.base import TorchController
from spill_hls.loop import run_loop
from spill_hls.sim.sets import training_seeds
from spill_hls.training.common import kernel_threads, tune_threads
from spill_hls.training.distill import DistillConfig, fit_loss, sequence_actions, shadow_rollout
from spill_hls.training.losses import sdf_loss
from spill_hls.training.spills import draw


def _median_step(step: Callable[[], None], repeats: int, env: dict[str, str] | None = None) -> float:
    saved = {k: os.environ.get(k) for k in env or {}}
    os.environ.update(env or {})
    try:
        step()  # warm-up
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            step()
            times.append(time.perf_counter() - t)
        return statistics.median(times)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--hidden", type=int, nargs="+", default=[16, 64])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=kernel_threads(), help="kernel threads of the last column")
    args = ap.parse_args()
    tune_threads()
    spills = draw(training_seeds(args.batch))
    t = time.perf_counter()
    errors, prev, labels = shadow_rollout(GRUController(16), HarmonicObserver(), spills, 0.0)
    rollout = time.perf_counter() - t
    print(
        f"batch {args.batch}, {platform.machine()} ({platform.processor() or 'cpu'}), "
        f"{os.cpu_count()} CPUs, {torch.get_num_threads()} torch thread, torch {torch.__version__}, "
        f"{date.today()}; load average before: {os.getloadavg()[0]:.2f}\n"
    )
    n = args.threads
    print(
        "| controller | loop step (s) | teacher-forced, torch (s) | kernel, 1 thread (s) "
        f"| kernel, {n} threads (s) | speed-up over the loop: torch / kernel 1 / kernel {n} |\n"
        "|---|---|---|---|---|---|"
    )
    students: list[tuple[str, TorchController]] = [(f"GRU H = {h}", GRUController(h)) for h in args.hidden]
    students.append(("TCN 16 channels", TCNController(16)))
    for name, ctrl in students:
        torch.manual_seed(0)
        opt = torch.optim.Adam(ctrl.parameters(), lr=1e-3)

        def loop_step(ctrl: TorchController = ctrl, opt: torch.optim.Adam = opt) -> None:
            loss = sdf_loss(run_loop(ctrl, spills).intensity)
            opt.zero_grad()
            loss.backward()
            opt.step()

        def forced_step(ctrl: TorchController = ctrl, opt: torch.optim.Adam = opt) -> None:
            loss = fit_loss(sequence_actions(ctrl, errors, prev), labels, DistillConfig.smooth)
            opt.zero_grad()
            loss.backward()
            opt.step()

        slow = _median_step(loop_step, args.repeats)
        aten = _median_step(forced_step, args.repeats, {"SPILL_HLS_GRU_KERNEL": "0"})
        if isinstance(ctrl, GRUController):
            one = _median_step(forced_step, args.repeats, {"SPILL_HLS_KERNEL_THREADS": "1"})
            many = _median_step(forced_step, args.repeats, {"SPILL_HLS_KERNEL_THREADS": str(n)})
            print(
                f"| {name} | {slow:.3f} | {aten:.3f} | {one:.3f} | {many:.3f} "
                f"| {slow / aten:.1f}x / {slow / one:.1f}x / {slow / many:.1f}x |",
                flush=True,
            )
        else:
            print(f"| {name} | {slow:.3f} | {aten:.3f} | | | {slow / aten:.1f}x / - / - |", flush=True)
    print(
        f"\nOne DAgger rollout of {args.batch} spills (observer teacher + GRU-16 student, "
        f"no gradient): {rollout:.1f} s. Load average after: {os.getloadavg()[0]:.2f}."
    )


if __name__ == "__main__":
    main()
