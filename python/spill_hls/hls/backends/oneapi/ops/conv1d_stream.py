"""How the oneAPI backend builds conv1d_stream (its loops' #pragma unroll factors)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule, Unroll, nest_unrolls
from spill_hls.hls.backends.oneapi.notes import built_note
from spill_hls.ir.ops.conv1d_stream import Conv1DStream


def schedule(ly: Conv1DStream) -> Schedule:
    m = ly.multipliers()
    u_out, u_in, u_tap = nest_unrolls((ly.c_out, ly.c_in, ly.kernel_size), m)
    built = u_out * u_in * u_tap
    return Schedule(
        unrolls=(
            Unroll("unroll_out", u_out, "output channels"),
            Unroll("unroll_in", u_in, "input channels"),
            Unroll("unroll_tap", u_tap, "taps"),
        ),
        multipliers=(built,),
        unbuilt=built_note(ly, "W x", ly.reuse_factor, ly.products(), m, built),
    )
