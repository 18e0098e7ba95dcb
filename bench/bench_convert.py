"""Convert + csim build time: spill-hls vs hls4ml 1.3.0, GRU with H = 8 and H = 64, one run.

spill-hls: `convert()` of a GRUController(H) model.pt, then cmake configure + build of its csim.
hls4ml: `convert_from_pytorch_model` + `compile()` of an equivalent torch GRU(2H -> H) at the
same default precision ap_fixed<16,6,AP_RND,AP_SAT>, io_parallel, Vivado backend.
Needs `pip install hls4ml==1.3.0 quantizers==1.2.2` (bench only). Usage:
    python bench/bench_convert.py [--out bench/results/convert.md]
"""

from __future__ import annotations

import argparse
import datetime
import platform
import subprocess
import tempfile
import time
from pathlib import Path

import torch

from spill_hls.artifact import save_model
from spill_hls.controllers import GRUController
from spill_hls.convert.api import convert

PRECISION = "ap_fixed<16,6,AP_RND,AP_SAT>"


def spill_hls_time(h: int, root: Path) -> float:
    model = save_model(root / f"gru{h}.pt", GRUController(h))
    t = time.perf_counter()
    project = convert(model, root / f"spill_gru{h}") and root / f"spill_gru{h}"
    subprocess.run(
        ["cmake", "-S", str(project), "-B", str(project / "build")], check=True, capture_output=True
    )
    subprocess.run(["cmake", "--build", str(project / "build"), "-j2"], check=True, capture_output=True)
    return time.perf_counter() - t


class TorchGRU(torch.nn.Module):
    def __init__(self, h: int) -> None:
        super().__init__()
        self.gru = torch.nn.GRU(2 * h, h, batch_first=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y, _ = self.gru(x)
        return y


def hls4ml_time(h: int, root: Path) -> float:
    import hls4ml

    model = TorchGRU(h).eval()
    t = time.perf_counter()
    cfg = hls4ml.utils.config_from_pytorch_model(
        model, (1, 2 * h), default_precision=PRECISION, granularity="name", backend="Vivado"
    )
    hm = hls4ml.converters.convert_from_pytorch_model(
        model,
        hls_config=cfg,
        output_dir=str(root / f"hls4ml_gru{h}"),
        backend="Vivado",
        io_type="io_parallel",
    )
    hm.compile()
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="bench/results/convert.md")
    args = ap.parse_args()
    import hls4ml

    rows = []
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        for h in (8, 64):
            ours = spill_hls_time(h, root)
            theirs = hls4ml_time(h, root)
            rows.append((h, ours, theirs))
            print(
                f"GRU H={h}: spill-hls {ours:.2f} s, hls4ml {theirs:.2f} s, {theirs / ours:.1f}x", flush=True
            )
    cpu = subprocess.run(
        ["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True, text=True
    ).stdout.strip()
    lines = [
        "# Convert + csim build time: spill-hls vs hls4ml 1.3.0",
        "",
        f"Date: {datetime.date.today()}; machine: {cpu}, {platform.machine()}, 2 cores (shared); "
        f"Python {platform.python_version()}, torch {torch.__version__}, hls4ml {hls4ml.__version__}.",
        "",
        "Command: `python bench/bench_convert.py`",
        "",
        "spill-hls: `convert()` of a GRUController(H) model.pt + `cmake -S P -B P/build` + "
        "`cmake --build P/build -j2`"
        " (its own ap_types headers). hls4ml: `config_from_pytorch_model` + `convert_from_pytorch_model` + "
        f"`compile()` of torch `nn.GRU(2H, H)` (the same cell), {PRECISION}, io_parallel, Vivado backend.",
        "",
        "| H | spill-hls (s) | hls4ml (s) | speed-up |",
        "|---|---|---|---|",
        *[f"| {h} | {a:.2f} | {b:.2f} | {b / a:.1f}x |" for h, a, b in rows],
        "",
        "Target: at least 3x faster.",
        "",
    ]
    Path(args.out).write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
