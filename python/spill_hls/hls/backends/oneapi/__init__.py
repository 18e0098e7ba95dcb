"""The Intel oneAPI backend: ac_fixed types, a SYCL kernel and the Intel CMake targets.

Intel's compiler has no function pipeline to share multipliers over, so its schedule is the loop
nest's: each product loop unrolls by `#pragma unroll n` (SPILL_UNROLL), the innermost first, as
far as the op's multipliers (products / reuse factor) allow, and the rolled rest of the nest is
the cycles each multiplier is reused over (hls4ml's oneAPI dense kernels unroll and roll their
products the same way). The factors divide the loops' trip counts, so every multiplier is busy
in every iteration; where that builds fewer multipliers than the reuse factor asks, the estimate
costs the ones built and says so. A reuse factor of an op without product loops (pid, clip) is
not built, and the estimate says that too.
"""

from __future__ import annotations

from spill_hls.hls.backends.base import Backend, op_schedules
from spill_hls.hls.backends.common import COMMON_FILES

ONEAPI = Backend(
    name="oneapi",
    files=(
        ("spill_types.h.j2", "firmware/spill_types.h"),
        *COMMON_FILES,
        ("kernel.h.j2", "src/kernel.h"),
        ("CMakeLists.txt.j2", "CMakeLists.txt"),
        ("README.md.j2", "README.md"),
    ),
    copied=(("spill_pragmas.h", "firmware/spill_pragmas.h"),),
    includes=("fixed", "ac_types"),
    schedules=op_schedules(__name__),
    unroll_spelling="#pragma unroll {n}",
)
