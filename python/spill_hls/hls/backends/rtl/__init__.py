"""The RTL backend: each tick of a fixed-point controller traced into da4ml (distributed
arithmetic: constant matrix-vector products as adder graphs, the tables as unary lookups) and
written as pipelined Verilog under a top of the project's own that holds the state; simulated by
Verilator against the emulator and synthesised by yosys (`spill-hls verify`).

Its schedule is the Vitis backend's (the HLS estimate of the same controller, printed beside the
synthesis); the float observer has no fixed-point trace and is refused in one line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from spill_hls.hls.backends.base import Backend
from spill_hls.hls.backends.vitis import VITIS


def generate(ir: Any, root: Path) -> Any:
    """Write the project's hardware (project.py); da4ml is imported only here."""
    from spill_hls.hls.backends.rtl.project import write_rtl

    return write_rtl(ir, root)


RTL = Backend(
    name="rtl",
    files=(),
    copied=(),
    includes=(),
    schedules={k: v for k, v in VITIS.schedules.items() if k != "observer"},
    unroll_spelling=VITIS.unroll_spelling,
    generate=generate,
)
