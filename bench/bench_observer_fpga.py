"""The harmonic observer on the FPGA: `convert` + `verify` of builtin:observer and
builtin:observer-gru16 on the 1000 evaluation spills (SDF loss, bit accuracy against the csim,
wall times), and the estimate of the observer's float datapath against its number of multiply-add
lanes (the reuse factor), to show what fits the 100 us tick.

Usage: python bench/bench_observer_fpga.py [--spills 1000] [--threads 2] [--out FILE]
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import platform
import tempfile
import time
from pathlib import Path

import torch

from spill_hls.artifact import load_model
from spill_hls.controllers.base import spill_config_of
from spill_hls.convert.api import convert
from spill_hls.convert.precision import config_from_dict
from spill_hls.estimate.estimate import estimate
from spill_hls.ir import load_ir
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.verify.check import verify_project
from spill_hls.verify.emulator import EmulatedController

MODELS = ("builtin:observer", "builtin:observer-gru16")
LANES = (1, 2, 4, 8, 16)


def loop_times(project: Path, spills: int, threads: int) -> tuple[float, float]:
    """Seconds of the float torch model's closed loop and of the emulator's, on the same spills."""
    ir = load_ir(project)
    controller = load_model(str(project / "model.pt")).eval()
    batch = SpillBatch.draw(evaluation_seeds(spills), spill_config_of(controller))
    with torch.no_grad():
        t0 = time.perf_counter()
        run_loop(controller, batch)
        t1 = time.perf_counter()
        run_loop(EmulatedController(ir, threads=threads), batch)
        t2 = time.perf_counter()
    return t1 - t0, t2 - t1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spills", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("bench/results/observer_fpga.md"))
    args = ap.parse_args()
    rows, lanes_rows, speed = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for model in MODELS:
            project = Path(tmp) / model.split(":")[1]
            t0 = time.perf_counter()
            convert(model, project)
            t_convert = time.perf_counter() - t0
            t0 = time.perf_counter()
            r = verify_project(project, spills=args.spills, threads=args.threads)
            t_verify = time.perf_counter() - t0
            e = r.estimate or {}
            t_float, t_emu = loop_times(project, args.spills, args.threads)
            speed.append(
                f"| `{model}` | {t_float:.1f} s | {t_emu:.1f} s | "
                f"{1e6 * t_emu / (args.spills * 430):.1f} us | {t_float / t_emu:.1f}x |"
            )
            rows.append(
                f"| `{model}` | {r.sdf_float.mean():.4f} | {r.sdf_fixed.mean():.4f} | "
                f"{r.sdf_loss.mean():+.5f} | {r.sdf_loss.max():+.4f} | "
                f"{r.bit.summary() if r.bit else 'not checked'} | {e.get('latency_cycles')} "
                f"({e.get('latency_us', 0):.1f} us) | {e.get('dsp')} | {e.get('lut')} | {e.get('ff')} | "
                f"{e.get('bram')} | {t_convert:.1f} s | {t_verify:.1f} s |"
            )
            if model == "builtin:observer":
                products = load_ir(project).layers[0].products()
                for n in LANES:
                    reuse = math.ceil(products / n)
                    cfg = config_from_dict({"LayerName": {"observer": {"ReuseFactor": reuse}}})
                    p = Path(tmp) / f"lanes{n}"
                    convert(model, p, cfg)
                    est = estimate(load_ir(p))
                    lanes_rows.append(
                        f"| {n} | {reuse} | {est.dsp} | {est.lut} | {est.ff} | {est.latency_cycles} | "
                        f"{est.latency_us:.1f} us | {'yes' if est.fits_latency else 'no'} |"
                    )
    when = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    machine = f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}"
    text = "\n".join(
        [
            "# The harmonic observer on the FPGA",
            "",
            f"`python bench/bench_observer_fpga.py --spills {args.spills} --threads {args.threads}`, "
            f"{when} UTC, {machine}. Each model is converted with the defaults (`spill-hls convert "
            "MODEL`) and verified on the evaluation spills (`spill-hls verify`): the float model and the "
            "emulator in the same closed loop, the emulator's action words against the csim's on 20 "
            "spills x 430 ticks, the estimate on the default part (xcu50, 5 ns).",
            "",
            "| model | SDF float | SDF fixed | loss, mean | loss, worst spill | bit accuracy | latency, "
            "cycles | DSP48E2 | LUT | FF | BRAM18K | convert | verify |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
            *rows,
            "",
            f"Closed loop on the {args.spills} spills, this machine: the float torch model (float64 "
            f"inside the observer) against the emulator ({args.threads} threads), spill model included:",
            "",
            "| model | torch float | emulator | per spill-tick | speed-up |",
            "|---|---|---|---|---|",
            *speed,
            "",
            "The observer's datapath is float32 (IR.md, `observer`): a tick is about 2 x 10^4 float "
            "products, dominated by the bank's covariance updates (9 hypotheses x 3 n^2, n = 24). "
            "The estimate runs them on L multiply-add lanes (an fmul of 3 DSPs and an fadd of 2, "
            "pipelined at II = 1, from public Vitis HLS csynth reports), then the dependent chains of "
            "divisions, square roots, logs and exps of each hypothesis one after another. Not "
            "calibrated against a synthesis of this op (none is published; `verify` says so):",
            "",
            "| lanes L | reuse factor | DSP48E2 | LUT | FF | cycles | latency at 5 ns | within 100 us |",
            "|---|---|---|---|---|---|---|---|",
            *lanes_rows,
            "",
            "The default is 4 lanes (20 DSPs): the products take about 5,200 cycles and the chains "
            "about 9,100, 72 us of the 100 us tick. One lane (5 DSPs) does not fit; beyond 4 lanes the "
            "serial chains dominate, and overlapping the hypotheses' chains (pipelining the bank "
            "loop over hypotheses) is the next saving, not more lanes.",
            "",
        ]
    )
    args.out.write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
