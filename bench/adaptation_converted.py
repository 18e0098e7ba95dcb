"""The adaptation experiment's figures from the converted design: one project converted for the
nominal machine, reloaded with each machine's identified constants (those the loop rebuilt after
its safe spills), verified on that machine in the closed loop and bit for bit against its csim.

    python bench/adaptation_converted.py --cells experiments/adaptation/cells \
        -o bench/results/adaptation/converted.json

Each machine: `spill-hls constants builtin:observer --project P --plant identified.json`, then
`spill-hls verify P --constants machine.bin --machine identified.json --plant true.json --spills N
--csim-spills N --json`: the fixed point's loss on the true machine against the float observer the
loop deployed (built for the identified machine).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MODEL = "builtin:observer"


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "spill_hls", *args], capture_output=True, text=True)


def _identified(record: dict) -> str | None:
    """The plant label the loop rebuilt the observer for (its first identified step)."""
    for step in record["steps"]:
        if "identified" in step:
            return str(step["controller"])
    return None


def _verify_one(project: Path, record: dict, spills: int, tmp: Path) -> dict:
    from spill_hls.sim.config import SpillConfig
    from spill_hls.sim.plant import machine_document, parse_pairs

    label = _identified(record)
    true = SpillConfig(
        **{k: tuple(v) if isinstance(v, list) else v for k, v in record["cell"]["machine"].items()}
    )
    if label is None:
        return {"label": record["label"], "error": "no identified step"}
    ident_json, true_json, words = tmp / "identified.json", tmp / "true.json", tmp / "machine.bin"
    ident_json.write_text(json.dumps(machine_document(parse_pairs(label))))
    true_json.write_text(json.dumps(machine_document(true)))
    words.unlink(missing_ok=True)
    c = _cli("constants", MODEL, "--project", str(project), "--plant", str(ident_json), "-o", str(words))
    if c.returncode:
        return {"label": record["label"], "error": (c.stderr or c.stdout).strip()}
    t0 = time.perf_counter()
    v = _cli(
        "verify", str(project), "--constants", str(words), "--machine", str(ident_json),
        "--plant", str(true_json),
        "--spills", str(spills), "--csim-spills", str(spills), "--json",
    )  # fmt: skip
    try:
        out = json.loads(v.stdout)
    except json.JSONDecodeError:
        return {"label": record["label"], "error": (v.stderr or v.stdout).strip()[-400:]}
    return {
        "label": record["label"],
        "wall_s": round(time.perf_counter() - t0, 1),
        **{k: out.get(k) for k in ("bit_exact", "csim_spills", "sdf_float_mean", "sdf_fixed_mean",
                                   "sdf_loss_mean", "sdf_loss_max", "passed", "failures")},
    }  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", required=True, metavar="DIR", help="experiment adaptation's cells")
    ap.add_argument("--spills", type=int, default=20, help="closed-loop and csim spills (20)")
    ap.add_argument("--project", metavar="DIR", help="a converted builtin:observer (converted if absent)")
    ap.add_argument("-o", "--output", required=True)
    args = ap.parse_args()
    records = [json.loads(p.read_text()) for p in sorted(Path(args.cells).glob("adaptation-*.json"))]
    done: dict[str, dict] = {}
    out = Path(args.output)
    if out.exists():  # resume
        done = {r["label"]: r for r in json.loads(out.read_text())["machines"]}
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        project = Path(args.project) if args.project else tmp / "observer_hls"
        if not project.exists():
            c = _cli("convert", MODEL, "-o", str(project))
            if c.returncode:
                sys.exit(f"convert failed: {c.stderr.strip()}")
        for record in records:
            if record["label"] in done:
                continue
            row = _verify_one(project, record, args.spills, tmp)
            done[row["label"]] = row
            print(json.dumps(row), flush=True)
            out.write_text(
                json.dumps({"model": MODEL, "spills": args.spills, "machines": list(done.values())}, indent=1)
            )
    rows = list(done.values())
    ok = [r for r in rows if "error" not in r]
    print(
        f"{len(ok)}/{len(rows)} machines verified; bit-exact {sum(bool(r['bit_exact']) for r in ok)}; "
        f"largest |SDF loss| {max((abs(r['sdf_loss_mean']) for r in ok), default=float('nan')):.5f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
