"""How the Vitis backend builds observer (what kernels.h's pragmas read)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule
from spill_hls.hls.backends.common import lanes_unroll
from spill_hls.ir.ops.observer import Observer


def schedule(ly: Observer) -> Schedule:
    lanes = ly.multipliers()
    return Schedule(unrolls=(lanes_unroll(lanes),), multipliers=(lanes,))
