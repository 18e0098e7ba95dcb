"""The harmonic observer on the evaluation spills, beside the PID and the GRU, and what each of
its parts is worth (ablations: one mains hypothesis, no nowcast, no bias, hard gate only).

    python bench/bench_observer.py --spills 1000 --model builtin:observer

Prints a markdown table (mean +- std SDF, median, 10 % quantile, wall time) for
bench/results/observer.md. One torch thread (the loop is small ops).
"""

from __future__ import annotations

import argparse
import platform
import time
from datetime import date

import torch

from spill_hls.artifact import load_model_with_payload
from spill_hls.controllers import HarmonicObserver
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.training.common import tune_threads
from spill_hls.training.evaluate import batch_sdf
from spill_hls.training.spills import draw


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spills", type=int, default=1000)
    ap.add_argument("--model", default="builtin:observer")
    ap.add_argument("--compare", nargs="*", default=["builtin:pid", "builtin:gru16"])
    ap.add_argument("--no-ablations", action="store_true")
    args = ap.parse_args()
    tune_threads()
    spills = draw(evaluation_seeds(args.spills))
    obs = load_model_with_payload(args.model)[0]
    rows: list[tuple[str, torch.nn.Module]] = [(m, load_model_with_payload(m)[0]) for m in args.compare]
    rows.append((args.model, obs))
    if isinstance(obs, HarmonicObserver) and not args.no_ablations:
        p = obs.params
        for label, change in (
            ("one mains hypothesis", {"bank": 1}),
            ("no nowcast", {"nowcast": 0.0}),
            ("bias not cancelled", {"bias_gain": 0.0}),
        ):
            rows.append((f"{args.model}, {label}", HarmonicObserver(obs.config, p.replace(**change))))
    print(
        f"{args.spills} evaluation spills, {platform.machine()} {torch.get_num_threads()} thread(s), "
        f"torch {torch.__version__}, {date.today()}\n"
    )
    print("| controller | SDF mean ± std | median | 10 % quantile | wall (s) |\n|---|---|---|---|---|")
    for label, ctrl in rows:
        t0 = time.perf_counter()
        sdf = batch_sdf(ctrl, spills)
        wall = time.perf_counter() - t0
        print(
            f"| {label} | {sdf.mean():.4f} ± {sdf.std():.4f} | {sdf.median():.4f} | "
            f"{sdf.quantile(0.1):.4f} | {wall:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
