"""A training step through the closed loop against the teacher-forced step of distillation,
side by side in one run at the same batch, for GRUs and the TCN.

    python bench/bench_distill_speed.py [--batch 256] [--hidden 16 64] [--repeats 3]

Loop step: run_loop over 430 cycles (spill model + controller per cycle), 1 - SDF, full BPTT,
Adam. Teacher-forced step: `spill_hls.training.distill.sequence_actions` over the recorded
430-tick sequences (GRU: one fused torch.nn.GRU call on the folded (3H, 2) input weights; TCN:
one causal convolution per layer), the distillation's fit loss, Adam. Also the
cost of one DAgger rollout (teacher and student in the loop, no gradient) per spill, which a
distillation round pays once for many fitting steps. One torch thread; median of `repeats`.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from datetime import date

import torch

from spill_hls.controllers import GRUController, HarmonicObserver, TCNController
from spill_hls.controllers.base import TorchController
from spill_hls.loop import run_loop
from spill_hls.sim.sets import training_seeds
from spill_hls.training.common import tune_threads
from spill_hls.training.distill import DistillConfig, fit_loss, sequence_actions, shadow_rollout
from spill_hls.training.losses import sdf_loss
from spill_hls.training.spills import draw


def _median_step(step, repeats: int) -> float:
    step()  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        step()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--hidden", type=int, nargs="+", default=[16, 64])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    tune_threads()
    spills = draw(training_seeds(args.batch))
    t = time.perf_counter()
    errors, prev, labels = shadow_rollout(GRUController(16), HarmonicObserver(), spills, 0.0)
    rollout = time.perf_counter() - t
    print(
        f"batch {args.batch}, {platform.machine()}, {torch.get_num_threads()} thread, "
        f"torch {torch.__version__}, {date.today()}\n"
    )
    print("| controller | loop step (s) | teacher-forced step (s) | speed-up |\n|---|---|---|---|")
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

        slow, fast = _median_step(loop_step, args.repeats), _median_step(forced_step, args.repeats)
        print(f"| {name} | {slow:.3f} | {fast:.3f} | {slow / fast:.1f}x |", flush=True)
    print(
        f"\nOne DAgger rollout of {args.batch} spills (observer teacher + GRU-16 student, "
        f"no gradient): {rollout:.1f} s."
    )


if __name__ == "__main__":
    main()
