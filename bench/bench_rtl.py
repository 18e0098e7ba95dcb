"""Hardware truth for the fixed-point controllers (issue 34): each model converted with
`--backend rtl`, verified (Verilator's RTL against the emulator word for word over the csim
spills), synthesised by yosys for UltraScale+, optionally placed on an ECP5 by nextpnr; the HLS
estimate of the same model beside it; the wall time of every step. Writes bench/results/rtl.md.

    python bench/bench_rtl.py --models builtin:pid builtin:gru16 --place builtin:pid builtin:gru16
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results" / "rtl.md"
#: Rows already measured (a long model is measured once across runs).
CACHE = Path(tempfile.gettempdir()) / "spill-hls-bench-rtl-cache.json"


def _run(cmd: list[str]) -> tuple[str, float]:
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode not in (0, 1):  # 1: verify ran and failed a check; its JSON says which
        raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    return p.stdout, wall


def one(model: str, spills: int, csim_spills: int, place: bool, work: Path) -> dict[str, Any]:
    from spill_hls.errors import SpillHlsError
    from spill_hls.hls.backends.rtl.synth import place_ecp5

    out = work / model.replace(":", "_")
    exe = [sys.executable, "-m", "spill_hls"]
    _, convert_s = _run([*exe, "convert", model, "--backend", "rtl", "-o", str(out)])
    cmd = [*exe, "verify", str(out), "--spills", str(spills), "--csim-spills", str(csim_spills), "--json"]
    text, verify_s = _run(cmd)
    v = json.loads(text)
    rtl = json.loads((out / "rtl.json").read_text())
    row = {"model": model, "convert_s": convert_s, "verify_s": verify_s, "verify": v, "rtl": rtl}
    if place:
        s = v["synthesis"]
        try:
            p = place_ecp5(out, clock_mhz=1e3 / s["clock_period_ns"])
            s["place"], s["latency_placed_ns"] = p, s["latency_cycles"] * 1e3 / p["fmax_mhz"]
        except SpillHlsError as exc:
            row["place_error"] = str(exc)
    return row


def _fmt(r: dict[str, Any]) -> list[str]:
    v, s = r["verify"], r["verify"].get("synthesis", {})
    p = s.get("place") or {}
    placed = (
        f"{p['fmax_mhz']:.1f} MHz ({'meets' if p['meets_target'] else 'fails'} {p['target_mhz']:g}); "
        f"{s['latency_placed_ns']:.1f} ns"
        if p
        else r.get("place_error", "-")
    )
    return [
        f"| {r['model']} | {'yes' if v['bit_exact'] else 'NO'} ({v['csim_spills']} spills) "
        f"| {v['sdf_loss_mean']:+.5f} | {s['latency_cycles']} ({s['latency_ns']:.0f} ns at "
        f"{s['clock_period_ns']:g} ns) | {placed} | {s['lut']} | {s['ff']} | {s['carry']} | {s['dsp']} "
        f"| {s['bram']:g} | {s['lutram']} "
        f"| {v['latency_cycles']} cyc / {v['dsp']} DSP / {v['lut']} LUT / {v['ff']} FF "
        f"| {r['convert_s']:.0f} | {s['simulator_build_s']:.0f} + {s['simulation_s']:.1f} "
        f"| {s['wall_s']:.0f} | {(p.get('synth_s', 0) + p.get('place_s', 0)):.0f} | {r['verify_s']:.0f} |"
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", nargs="+", default=["builtin:pid", "builtin:gru16"])
    ap.add_argument("--place", nargs="*", default=[], help="models also placed on an ECP5 by nextpnr")
    ap.add_argument("--spills", type=int, default=20, help="closed-loop spills of verify (default 20)")
    ap.add_argument("--csim-spills", type=int, default=20, help="spills compared word for word")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    done = json.loads(CACHE.read_text()) if CACHE.is_file() else {}
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-rtl-") as tmp:
        for m in args.models:
            key = f"{m} place={m in args.place} spills={args.spills}/{args.csim_spills}"
            if key not in done:  # a row measured by an earlier run of the same arguments is kept
                print(f"{m} ...", flush=True)
                done[key] = one(m, args.spills, args.csim_spills, m in args.place, Path(tmp))
                CACHE.write_text(json.dumps(done))
            rows.append(done[key])
            print(_fmt(rows[-1])[0], flush=True)
    tool = rows[0]["verify"]["synthesis"]["tool"] if rows else "-"
    placer = next(
        (r["verify"]["synthesis"]["place"]["tool"] for r in rows if r["verify"]["synthesis"].get("place")),
        "-",
    )
    lines = [
        "# RTL backend: simulated and synthesised figures",
        "",
        f"`python bench/bench_rtl.py {' '.join(sys.argv[1:])}` on {platform.node()} "
        f"({platform.machine()}, {platform.processor() or 'cpu'}), "
        f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC.",
        "",
        f"Synthesis: {tool} (UltraScale+ cells, no vendor tool). Place and route: {placer} on "
        "LFE5U-85F, a Lattice ECP5, at the design's clock as the target. Latency is counted in "
        "Verilator's simulation of the top (start edge to valid). The HLS estimate is the project "
        "estimator's for the same IR under the Vitis schedule (reuse factors as converted). Wall "
        "times in seconds on this machine's 2 shared cores.",
        "",
        "| model | bit-exact vs emulator | SDF loss | latency cycles | placed Fmax; latency | LUT | FF "
        "| CARRY | DSP | BRAM36 | LUTRAM/SRL | HLS estimate | convert s | Verilator build + run s "
        "| yosys s | nextpnr s | verify s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines += _fmt(r)
    lines += [
        "",
        "da4ml's own figures for the same designs (its cost model, not synthesis):",
        "",
        "| model | pipeline stages | state bits | da4ml LUT estimate | da4ml register bits |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        t = r["rtl"]
        cost, regs = f"{t['da4ml_cost_lut']:.0f}", t["da4ml_reg_bits"]
        lines.append(f"| {r['model']} | {t['stages']} | {t['state_bits']} | {cost} | {regs} |")
    lines += [
        "",
        "The RTL cost model (bench/results/rtl_cost.md, fitted on tiny designs) against these counts:",
        "",
        "| model | cost model LUT | yosys LUT | error | cost model FF | yosys FF |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        s = r["verify"]["synthesis"]
        m = s.get("model_estimate")
        if m:
            err = f"{100 * (m['lut'] - s['lut']) / s['lut']:+.0f} %"
            lines.append(
                f"| {r['model']} | {m['lut']:.0f} | {s['lut']} | {err} | {m['ff']:.0f} | {s['ff']} |"
            )
    lines += ["", *(f"{r['model']}: place and route {r['place_error']}." for r in rows if "place_error" in r)]
    args.out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
