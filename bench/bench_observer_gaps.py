"""The FPGA observer through beam gaps (review H3): the SDF of builtin:observer and
builtin:observer-gru16 converted (the C++ emulator, bit-exact with the csim) against their torch
float models on the same evaluation spills, each with one random gap in what the controller reads
(`spill_hls.sim.gaps.random_gaps`: 1-10 ms at a random tick; the spill model goes on), and on the
same spills without gaps.

Usage: python bench/bench_observer_gaps.py [--spills 200] [--seed 0] [--threads 2]
           [--label TEXT] [--append] [--out FILE]
`--append` adds the rows to an existing FILE (for a run of another version of the kernel, named
by --label); without it FILE is written anew.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import tempfile
from pathlib import Path

import numpy as np
import torch

from spill_hls.artifact import load_model
from spill_hls.controllers.base import spill_config_of
from spill_hls.convert.api import convert
from spill_hls.ir import load_ir
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch
from spill_hls.sim.gaps import random_gaps
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.verify.emulator import EmulatedController

MODELS = ("builtin:observer", "builtin:observer-gru16")


def closed_loops(model: str, project: Path, spills: int, seed: int, threads: int) -> dict[str, np.ndarray]:
    """Per-spill SDFs {float, fixed} x {gaps, none} and the float/fixed actions' finiteness."""
    controller = load_model(model).double().eval()
    batch = SpillBatch.draw(evaluation_seeds(spills), spill_config_of(controller), dtype=torch.float64)
    mask = torch.as_tensor(random_gaps(spills, batch.config.cycles, seed))
    emulator = EmulatedController(load_ir(project), threads=threads)
    out = {}
    with torch.no_grad():
        for name, observed in (("gaps", mask), ("none", None)):
            f = run_loop(controller, batch, observed=observed)
            e = run_loop(emulator, batch, observed=observed)
            out[f"float_{name}"], out[f"fixed_{name}"] = f.sdf.numpy(), e.sdf.numpy()
            if observed is not None:
                out["float_outside"], out["fixed_outside"] = (
                    sdf_outside(r.intensity, observed).numpy() for r in (f, e)
                )
            out[f"float_finite_{name}"] = np.isfinite(f.action.numpy()).all(1)
            out[f"fixed_zero_tail_{name}"] = (e.action[:, -100:] == 0).all(1).numpy()
    return out


def sdf_outside(intensity: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Per-spill SDF of the ticks outside the gap (mask 1): how well the loop regulated apart from it."""
    n = mask.sum(1)
    m1, m2 = (intensity * mask).sum(1) / n, (intensity.square() * mask).sum(1) / n
    return m1.square() / m2


def row(model: str, label: str, r: dict[str, np.ndarray]) -> str:
    d = r["fixed_gaps"] - r["float_gaps"]
    worst = int(np.argmax(np.abs(d)))
    return (
        f"| `{model}` | {label} | {r['float_gaps'].mean():.4f} | {r['fixed_gaps'].mean():.4f} | "
        f"{d.mean():+.4f} | {d[worst]:+.3f} (spill {worst}) | {r['float_outside'].mean():.4f} | "
        f"{r['fixed_outside'].mean():.4f} | {int((~r['float_finite_gaps']).sum())} | "
        f"{int(r['fixed_zero_tail_gaps'].sum())} | {r['float_none'].mean():.4f} | "
        f"{r['fixed_none'].mean():.4f} | {(r['fixed_none'] - r['float_none']).mean():+.4f} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spills", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0, help="seed of the gaps")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--label", default="this branch", help="the kernel version of these rows")
    ap.add_argument("--append", action="store_true", help="add the rows to an existing --out")
    ap.add_argument("--out", type=Path, default=Path("bench/results/observer_gaps.md"))
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for model in MODELS:
            project = Path(tmp) / model.split(":")[1]
            convert(model, project)
            result = closed_loops(model, project, args.spills, args.seed, args.threads)
            rows.append(row(model, args.label, result))
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M")
    machine = f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}"
    command = (
        f"`python bench/bench_observer_gaps.py --spills {args.spills} --seed {args.seed} "
        f"--label '{args.label}'{' --append' if args.append else ''}`, {when} UTC, {machine}"
    )
    if args.append:
        text = args.out.read_text(encoding="utf-8").rstrip("\n") + "\n" + "\n".join(rows) + "\n"
        text += f"\n{args.label}: {command}.\n"
    else:
        text = "\n".join(
            [
                "# The FPGA observer through beam gaps",
                "",
                f"{command}. Each model is converted with the defaults (`spill-hls convert MODEL`); its "
                f"emulator (the project's own float32 kernel, bit-exact with the csim) and its torch float "
                f"model (float64 inside the observer) run the same closed loop on the first {args.spills} "
                "evaluation spills, each with one gap in what the controller reads: a length drawn "
                "uniformly in 10-100 ticks (1-10 ms), at a uniformly drawn start "
                f"(`spill_hls.sim.gaps.random_gaps`, seed {args.seed}; the spill model goes on, the SDF is "
                "that of the samples read, gap included; `outside the gap` leaves the gap's ticks out). The "
                "same spills without gaps on the right. "
                "`float NaN`: spills on which the float model's action was not finite; `fixed 0 A`: "
                "spills on which the emulator's action was exactly 0 for the last 100 ticks.",
                "",
                "| model | kernel | SDF float, gaps | SDF fixed, gaps | fixed - float, mean | worst spill | "
                "outside the gap, float | outside, fixed | float NaN | fixed 0 A | SDF float, no gap | "
                "SDF fixed, no gap | fixed - float |",
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
                *rows,
                "",
            ]
        )
    args.out.write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
