"""identify on the two reference spills (open loop, Mu2e-doc-33344, data nobody here made), and
compare-reference for the nominal model beside the model refitted to each; writes a Markdown
record with the commands, their output and wall times.

    python bench/reference_identify.py --reference-dir ../shared/reference-spills \
        -o bench/results/reference_identify.md
"""

from __future__ import annotations

import argparse
import datetime
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _run(cmd: list[str]) -> tuple[str, float]:
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return (out.stdout + out.stderr).rstrip(), time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference-dir", required=True, metavar="DIR")
    ap.add_argument("--spills", type=int, default=1000, help="model spills of compare-reference")
    ap.add_argument("-o", "--output", default="bench/results/reference_identify.md")
    args = ap.parse_args()
    cli = [sys.executable, "-m", "spill_hls"]
    ref = Path(args.reference_dir)
    lines = [
        "# identify on the reference spills",
        "",
        f"{datetime.date.today()}, {platform.machine()} {platform.processor() or ''}, "
        f"`python bench/reference_identify.py --reference-dir DIR --spills {args.spills}`.",
        "",
        "Each reference spill alone (open loop: latency and screening are not identifiable), then",
        "`compare-reference` for the nominal model and for the model with each identified machine.",
        "",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        machines = {}
        for name in ("Normal", "Pathological"):
            machine = Path(tmp) / f"{name}.json"
            cmd = [*cli, "identify", str(ref / f"{name}.txt"), "-o", str(machine)]
            out, wall = _run(cmd)
            machines[name] = machine
            lines += [f"## identify {name}.txt ({wall:.1f} s wall)", "", "```", out, "```", ""]
        for label, plant in [("nominal", None), *machines.items()]:
            cmd = [*cli, "compare-reference", "--spills", str(args.spills), "--reference-dir", str(ref)]
            if plant is not None:
                cmd += ["--plant", str(plant)]
            out, wall = _run(cmd)
            title = "the nominal model" if plant is None else f"the model identified from {label}.txt"
            lines += [f"## compare-reference, {title} ({wall:.1f} s wall)", "", "```", out, "```", ""]
    Path(args.output).write_text("\n".join(lines))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
