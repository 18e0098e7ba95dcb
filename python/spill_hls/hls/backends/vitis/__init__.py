"""The Vitis HLS backend: ap_fixed types, a CMake csim and a Vitis HLS script.

Its schedule is the function's `PIPELINE II = reuse factor` with its weight arrays partitioned by
the multipliers and `ALLOCATION` capping them (kernels.h's SPILL_PRAGMA lines); the pipeline
unrolls every loop in it, so its loops' SPILL_UNROLL factors are their trip counts. The float
observer is not pipelined: its row loops unroll by its lanes and ALLOCATION caps its float
multipliers and adders at that many.
"""

from __future__ import annotations

from spill_hls.hls.backends.base import Backend, op_schedules
from spill_hls.hls.backends.common import COMMON_FILES

VITIS = Backend(
    name="vitis",
    files=(
        ("spill_types.h.j2", "firmware/spill_types.h"),
        *COMMON_FILES,
        ("CMakeLists.txt.j2", "CMakeLists.txt"),
        ("build_prj.tcl.j2", "build_prj.tcl"),
        ("README.md.j2", "README.md"),
    ),
    copied=(("spill_pragmas.h", "firmware/spill_pragmas.h"),),
    includes=("fixed", "ap_types"),
    schedules=op_schedules(__name__),
    unroll_spelling="HLS UNROLL factor = {n}",
)
