"""How the oneAPI backend builds dense (its loops' #pragma unroll factors)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule, Unroll, nest_unrolls
from spill_hls.hls.backends.oneapi.notes import built_note
from spill_hls.ir.ops.dense import Dense


def schedule(ly: Dense) -> Schedule:
    m = ly.multipliers()
    u_out, u_in = nest_unrolls((ly.n_out, ly.n_in), m)
    return Schedule(
        unrolls=(Unroll("unroll_out", u_out, "outputs"), Unroll("unroll_in", u_in, "inputs")),
        multipliers=(u_out * u_in,),
        unbuilt=built_note(ly, "W x", ly.reuse_factor, ly.products(), m, u_out * u_in),
    )
