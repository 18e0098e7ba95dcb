"""How the Vitis backend builds dense (what kernels.h's pragmas read)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule, Unroll
from spill_hls.ir.ops.dense import Dense


def schedule(ly: Dense) -> Schedule:
    n_out, n_in = ly.n_out, ly.n_in
    return Schedule(
        unrolls=(Unroll("unroll_out", n_out, "outputs"), Unroll("unroll_in", n_in, "inputs")),
        multipliers=(ly.multipliers(),),
    )
