"""How the Vitis backend builds conv1d_stream (what kernels.h's pragmas read)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule, Unroll
from spill_hls.ir.ops.conv1d_stream import Conv1DStream


def schedule(ly: Conv1DStream) -> Schedule:
    c_out, c_in, k = ly.c_out, ly.c_in, ly.kernel_size
    return Schedule(
        unrolls=(
            Unroll("unroll_out", c_out, "output channels"),
            Unroll("unroll_in", c_in, "input channels"),
            Unroll("unroll_tap", k, "taps"),
        ),
        multipliers=(ly.multipliers(),),
    )
