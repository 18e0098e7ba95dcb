"""How the Vitis backend builds gru (what kernels.h's pragmas read)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule, Unroll
from spill_hls.ir.ops.gru import GRU


def schedule(ly: GRU) -> Schedule:
    h, n_in = ly.hidden, ly.n_in
    return Schedule(
        unrolls=(
            Unroll("unroll_gate", 3 * h, "gate rows"),
            Unroll("unroll_ih", n_in, "W_ih x's inputs"),
            Unroll("unroll_hh", h, "W_hh h's inputs"),
        ),
        multipliers=(ly.multipliers_ih(), ly.multipliers_hh()),
    )
