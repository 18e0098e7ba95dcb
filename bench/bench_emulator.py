"""Closed-loop emulation of a GRU-64 on 1000 spills x 430 ticks: wall time of the float torch loop,
of the fixed-point emulator in the same loop, and of hls4ml 1.3.0's predict() stepping an
equivalent GRU(2H -> H) one tick per call with its state passed in and fed back, on a subset of
spills scaled up to 1000 x 430. Optionally (--autotune) the SDF loss at the autotuned precision.

Needs `pip install hls4ml==1.3.0 quantizers==1.2.2` for the hls4ml column (bench only). Usage:
    python bench/bench_emulator.py [--hidden 64] [--spills 1000] [--hls4ml-spills 8] [--out FILE]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from spill_hls.controllers import GRUController
from spill_hls.convert.frontend import build_ir
from spill_hls.convert.precision import HLSConfig
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.verify.emulator import EmulatedController

PRECISION = "ap_fixed<16,6>"


class _Timed(EmulatedController):
    """The emulator controller, with the time spent inside its steps summed."""

    seconds = 0.0

    def step(self, s: torch.Tensor) -> torch.Tensor:
        t = time.perf_counter()
        a = super().step(s)
        self.seconds += time.perf_counter() - t
        return a


def hls4ml_per_step(h: int, spills: int, steps: int, root: Path) -> tuple[float, float]:
    """(seconds per spill-tick, seconds per call) of hls4ml predict, one tick per call, state fed back."""
    import hls4ml

    class GRU(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.gru = torch.nn.GRU(2 * h, h, batch_first=True)

        def forward(self, x: torch.Tensor, h0: torch.Tensor) -> torch.Tensor:
            y, _ = self.gru(x, h0)
            return y

    m = GRU().eval()
    cfg = hls4ml.utils.config_from_pytorch_model(
        m, [(1, 2 * h), (h,)], default_precision=PRECISION, granularity="name", backend="Vivado"
    )
    hm = hls4ml.converters.convert_from_pytorch_model(
        m, hls_config=cfg, output_dir=str(root / "hls4ml"), backend="Vivado", io_type="io_parallel"
    )
    hm.compile()
    rng = np.random.default_rng(0)
    state = np.zeros((spills, h), np.float32)
    t = time.perf_counter()
    for _ in range(steps):
        x = rng.normal(0, 0.3, (spills, 1, 2 * h)).astype(np.float32)
        state = np.asarray(hm.predict([x, state]), dtype=np.float32).reshape(spills, h)
    dt = time.perf_counter() - t
    return dt / (spills * steps), dt / steps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hidden", type=int, default=64)
    ap.add_argument("--spills", type=int, default=1000)
    ap.add_argument("--hls4ml-spills", type=int, default=8)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="bench/results/emulator.md")
    args = ap.parse_args()
    torch.manual_seed(0)
    c = GRUController(args.hidden).eval()
    ir = build_ir(c, HLSConfig(), f"gru{args.hidden}", {})
    batch = SpillBatch.draw(evaluation_seeds(args.spills))
    T = batch.config.cycles
    torch.set_num_threads(1)
    with torch.no_grad():
        t = time.perf_counter()
        ref = run_loop(c, batch)
        t_float = time.perf_counter() - t
        emu = _Timed(ir, threads=args.threads)
        t = time.perf_counter()
        fix = run_loop(emu, batch)
        t_emu = time.perf_counter() - t
    n = args.spills * T
    print(f"float loop {t_float:.2f} s, emulator loop {t_emu:.2f} s (emulator steps {emu.seconds:.2f} s)")
    rows = [
        ("float torch loop (GRUController, float32)", t_float, t_float / n),
        (f"emulator in the loop ({args.threads} thread)", t_emu, t_emu / n),
        ("emulator steps alone", emu.seconds, emu.seconds / n),
    ]
    h4 = None
    try:
        import hls4ml

        with tempfile.TemporaryDirectory() as tmp:
            per, per_call = hls4ml_per_step(args.hidden, args.hls4ml_spills, T, Path(tmp))
        h4 = (per * n, per, per_call, hls4ml.__version__)
        rows.append(
            (
                f"hls4ml {hls4ml.__version__} predict, 1 tick per call, {args.hls4ml_spills} spills "
                "per call (scaled)",
                per * n,
                per,
            )
        )
        print(f"hls4ml {per * 1e6:.1f} us per spill-tick, {per_call * 1e3:.2f} ms per call")
    except ImportError:
        print("hls4ml not installed: its column is left out")
    loss = (ref.sdf - fix.sdf).double()
    lines = [
        f"# Emulator benchmark: GRU-{args.hidden}, {args.spills} spills x {T} ticks",
        "",
        f"{datetime.date.today().isoformat()}, {platform.machine()} {platform.processor() or ''}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}, torch {torch.__version__} "
        f"(1 torch thread).",
        f"Command: `python bench/bench_emulator.py --hidden {args.hidden} --spills {args.spills} "
        f"--hls4ml-spills {args.hls4ml_spills} --threads {args.threads}`",
        "",
        "Precision: converter defaults (ap_fixed<16,6,AP_RND,AP_SAT>, exact accumulators, "
        "1024-entry tables); "
        "hls4ml: ap_fixed<16,6> GRU(2H -> H), io_parallel, state passed in and fed back each call "
        "(stand-in inputs; the spill model is not in its loop, which only flatters it).",
        "",
        "| run | wall (s) for all spill-ticks | per spill-tick (us) |",
        "|---|---|---|",
        *[f"| {r} | {w:.2f} | {p * 1e6:.3f} |" for r, w, p in rows],
        "",
    ]
    if h4 is not None:
        lines += [
            f"Speed-up of the emulator over hls4ml predict per spill-tick: "
            f"{h4[1] / (emu.seconds / n):.0f}x "
            f"(emulator steps), {h4[1] / (t_emu / n):.0f}x (whole closed loop, physics included); "
            f"hls4ml costs {h4[2] * 1e3:.2f} ms per call.",
            "",
        ]
    lines += [
        f"SDF loss at the default precision (untrained GRU, mean / worst): {loss.mean():+.5f} / "
        f"{loss.max():+.5f}.",
        "",
    ]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
