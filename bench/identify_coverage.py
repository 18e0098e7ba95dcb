"""How well `spill-hls identify` recovers machines drawn from the adaptation prior.

For each of N random machines (training/adaptation.py MachinePrior): K spills under the PID on
that machine (its own adaptation spills), then identify; per parameter, the share of machines
whose interval covers the truth, the median absolute error, and the latency's accuracy.

    python bench/identify_coverage.py --machines 50 --spills 3 -o bench/results/identify_coverage.json
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
import torch

from spill_hls.artifact import load_model_with_payload
from spill_hls.identify.machine import identify_machine
from spill_hls.loop import run_loop
from spill_hls.sim import SpillConfig
from spill_hls.sim.sets import adaptation_seeds
from spill_hls.training.adaptation import AdaptationCell, MachinePrior
from spill_hls.training.spills import draw

TRUTH = {
    "latency": lambda c: c.latency,
    "f_screen": lambda c: c.f_screen,
    "slow_fraction": lambda c: c.slow_fraction,
    "slow_mean": lambda c: c.slow_mean,
    "ripple_amp": lambda c: c.ripple_amp,
    "mains_offset": lambda c: c.mains_freq - SpillConfig().mains_freq,
}


CONFIDENT = AdaptationCell.confident


def _covers(entry: dict) -> str:
    if entry["lo"] is None:
        return ""
    return " ok" if entry["lo"] <= entry["true"] <= entry["hi"] else " MISS"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--machines", type=int, default=50)
    ap.add_argument("--spills", type=int, default=3)
    ap.add_argument("--first", type=int, default=0, help="first machine number")
    ap.add_argument("-o", "--output", default=None)
    args = ap.parse_args()
    torch.set_num_threads(1)
    pid = load_model_with_payload("builtin:pid")[0]
    params = load_model_with_payload("builtin:observer")[0].params
    rows = []
    for m in range(args.first, args.first + args.machines):
        true = MachinePrior().draw(m)
        with torch.no_grad():
            res = run_loop(pid, draw(adaptation_seeds(m, args.spills), true))
        t0 = time.process_time()
        r = identify_machine(
            res.intensity.double().numpy(), res.action.double().numpy(), SpillConfig(), params
        )
        cpu = time.process_time() - t0
        row = {
            "machine": m,
            "cpu_s": round(cpu, 2),
            "lines_true": list(zip(true.extra_lines, true.extra_amps, strict=True)),
        }
        row["lines_found"] = r.lines
        row["latency_posterior"] = round(r.latency_posterior[int(r.estimates["latency"].value)], 4)
        for name, truth in TRUTH.items():
            e, t = r.estimates[name], float(truth(true))
            row[name] = {"true": t, "est": e.value, "lo": e.lo, "hi": e.hi, "identified": e.identified}
        rows.append(row)
        print(
            f"machine {m}: latency {true.latency} -> {int(r.estimates['latency'].value)}, "
            + ", ".join(
                f"{n} {row[n]['true']:.4g} -> {row[n]['est']:.4g}"
                + (
                    ""
                    if row[n]["lo"] is None
                    else (" ok" if row[n]["lo"] <= row[n]["true"] <= row[n]["hi"] else " MISS")
                )
                for n in TRUTH
                if n != "latency"
            )
            + f"; lines {row['lines_true']} -> {[(round(f, 1), round(x, 2)) for f, x in r.lines]}"
            + f"; {cpu:.1f} s",
            flush=True,
        )
        summarise(rows, args, final=False)
    summarise(rows, args, final=True)


def summarise(rows: list[dict], args: argparse.Namespace, final: bool) -> None:
    """The coverage summary of the machines so far; written to --output after every machine."""
    right = [r["latency"]["true"] == r["latency"]["est"] for r in rows]
    sure = [r["latency_posterior"] >= CONFIDENT for r in rows]
    summary = {
        "latency_correct": float(np.mean(right)),
        # the adaptation loop deploys only at this posterior: a confident wrong latency is the harm
        "latency_confident": float(np.mean(sure)),
        "latency_confident_wrong": int(sum(s and not c for s, c in zip(sure, right, strict=True))),
    }
    for name in TRUTH:
        if name == "latency":
            continue
        cov = [r[name]["lo"] <= r[name]["true"] <= r[name]["hi"] for r in rows if r[name]["lo"] is not None]
        err = [abs(r[name]["est"] - r[name]["true"]) for r in rows]
        summary[name] = {
            "coverage": float(np.mean(cov)) if cov else None,
            "median_abs_error": float(np.median(err)),
        }
    summary["cpu_s_per_spill"] = float(np.mean([r["cpu_s"] for r in rows])) / args.spills
    if final:
        print(json.dumps(summary, indent=1))
    if args.output:
        doc = {
            "machines": len(rows),
            "planned": args.machines,
            "spills": args.spills,
            "summary": summary,
            "rows": rows,
            "host": f"{platform.machine()}, torch {torch.__version__}, 1 thread",
            "date": time.strftime("%Y-%m-%d"),
        }
        with open(args.output, "w") as f:
            json.dump(doc, f, indent=1)


if __name__ == "__main__":
    main()
