"""Convert + csim build time: spill-hls vs hls4ml 1.3.0, GRU with H = 8 and H = 64, one run.

spill-hls: `convert()` of a GRUController(H) model.pt, then cmake configure + build of its csim
(its own ap_types headers; and, as an extra column, the vendor's headers via -DAP_TYPES_DIR).
hls4ml: `convert_from_pytorch_model` + `compile()` of an equivalent torch GRU(2H -> H) at the
same default precision ap_fixed<16,6,AP_RND,AP_SAT>, io_parallel, Vivado backend.
Each figure is the median of --repeats runs, interleaved so that load changes hit both tools.
Needs `pip install hls4ml==1.3.0 quantizers==1.2.2` (bench only). Usage:
    python bench/bench_convert.py [--repeats 3] [--out bench/results/convert.md]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import resource
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import torch

from spill_hls.artifact import save_model
from spill_hls.controllers import GRUController
from spill_hls.convert.api import convert
from spill_hls.vendor import vendor_ap_types_dir

PRECISION = "ap_fixed<16,6,AP_RND,AP_SAT>"


def _cpu() -> float:
    """CPU seconds of this process and its waited-for children (compilers), user + system."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _cmake(project: Path, build: Path, *args: str) -> tuple[float, float]:
    """(configure, build) seconds of the project's csim."""
    t0 = time.perf_counter()
    subprocess.run(["cmake", "-S", str(project), "-B", str(build), *args], check=True, capture_output=True)
    t1 = time.perf_counter()
    subprocess.run(["cmake", "--build", str(build), "-j2"], check=True, capture_output=True)
    return t1 - t0, time.perf_counter() - t1


def spill_hls_time(h: int, root: Path, run: int, vendor: Path | None) -> dict[str, float]:
    model = save_model(root / f"gru{h}_{run}.pt", GRUController(h))
    project = root / f"spill_gru{h}_{run}"
    c0, t = _cpu(), time.perf_counter()
    convert(model, project)
    out = {"convert": time.perf_counter() - t}
    out["configure"], out["build"] = _cmake(project, project / "build")
    out["cpu"] = _cpu() - c0
    out["total"] = out["convert"] + out["configure"] + out["build"]
    if vendor is not None:
        c, b = _cmake(project, project / "build_vendor", f"-DAP_TYPES_DIR={vendor}")
        out["vendor_total"] = out["convert"] + c + b
    return out


class TorchGRU(torch.nn.Module):
    def __init__(self, h: int) -> None:
        super().__init__()
        self.gru = torch.nn.GRU(2 * h, h, batch_first=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y, _ = self.gru(x)
        return y


def hls4ml_time(h: int, root: Path, run: int) -> tuple[float, float]:
    """(wall, CPU) seconds."""
    import hls4ml

    model = TorchGRU(h).eval()
    c0, t = _cpu(), time.perf_counter()
    cfg = hls4ml.utils.config_from_pytorch_model(
        model, (1, 2 * h), default_precision=PRECISION, granularity="name", backend="Vivado"
    )
    hm = hls4ml.converters.convert_from_pytorch_model(
        model,
        hls_config=cfg,
        output_dir=str(root / f"hls4ml_gru{h}_{run}"),
        backend="Vivado",
        io_type="io_parallel",
    )
    hm.compile()
    return time.perf_counter() - t, _cpu() - c0


def _med(xs: list[float]) -> float:
    return statistics.median(xs)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="bench/results/convert.md")
    args = ap.parse_args()
    import hls4ml

    vendor = vendor_ap_types_dir(fetch=True)
    rows = []
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        for h in (8, 64):
            ours: list[dict[str, float]] = []
            theirs: list[float] = []
            theirs_cpu: list[float] = []
            for run in range(args.repeats):
                ours.append(spill_hls_time(h, root, run, vendor))
                wall, cpu = hls4ml_time(h, root, run)
                theirs.append(wall)
                theirs_cpu.append(cpu)
            med = {k: _med([o[k] for o in ours]) for k in ours[0]}
            med["hls4ml_cpu"] = _med(theirs_cpu)
            rows.append((h, med, _med(theirs), min(o["total"] for o in ours), min(theirs)))
            print(
                f"GRU H={h}: spill-hls {med['total']:.2f} s (convert {med['convert']:.2f}, configure "
                f"{med['configure']:.2f}, build {med['build']:.2f}), hls4ml {_med(theirs):.2f} s, "
                f"{_med(theirs) / med['total']:.1f}x",
                flush=True,
            )
    load1 = os.getloadavg()[0]
    cpu = subprocess.run(
        ["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True, text=True
    ).stdout.strip()
    gxx = subprocess.run(["g++", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    has_vendor = vendor is not None
    lines = [
        "# Convert + csim build time: spill-hls vs hls4ml 1.3.0",
        "",
        f"Date: {datetime.date.today()}; machine: {cpu}, {platform.machine()}, {os.cpu_count()} cores "
        f"(shared; load average {load0:.1f} at the start, {load1:.1f} at the end); {gxx}; "
        f"Python {platform.python_version()}, torch {torch.__version__}, hls4ml {hls4ml.__version__}.",
        "",
        f"Command: `python bench/bench_convert.py --repeats {args.repeats}`",
        "",
        "spill-hls: `convert()` of a GRUController(H) model.pt + `cmake -S P -B P/build` + "
        "`cmake --build P/build -j2` (its own ap_types headers, default build: -O1). hls4ml: "
        "`config_from_pytorch_model` + `convert_from_pytorch_model` + `compile()` of torch "
        f"`nn.GRU(2H, H)` (the same cell), {PRECISION}, io_parallel, Vivado backend. Medians of "
        f"{args.repeats} interleaved runs (best run in brackets); CPU = user + system seconds of the "
        "process and its compilers, which the other jobs on a shared machine disturb less than wall time.",
        "",
        "| H | convert (s) | configure (s) | build (s) | spill-hls total (s) | hls4ml (s) | speed-up "
        "| CPU spill-hls / hls4ml (s) | CPU speed-up |"
        + (" spill-hls, vendor headers (s) |" if has_vendor else ""),
        "|---|---|---|---|---|---|---|---|---|" + ("---|" if has_vendor else ""),
        *[
            f"| {h} | {m['convert']:.2f} | {m['configure']:.2f} | {m['build']:.2f} | {m['total']:.2f} "
            f"({bo:.2f}) | {t:.2f} ({bt:.2f}) | {t / m['total']:.1f}x | {m['cpu']:.2f} / "
            f"{m['hls4ml_cpu']:.2f} | {m['hls4ml_cpu'] / m['cpu']:.1f}x |"
            + (f" {m['vendor_total']:.2f} |" if has_vendor else "")
            for h, m, t, bo, bt in rows
        ],
        "",
        "Target: at least 3x faster.",
        "",
    ]
    Path(args.out).write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
