"""How the oneAPI backend builds observer (its loops' #pragma unroll factors)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule
from spill_hls.hls.backends.common import lanes_unroll
from spill_hls.ir.ops.observer import Observer


def schedule(ly: Observer) -> Schedule:
    lanes = ly.multipliers()
    return Schedule(
        unrolls=(lanes_unroll(lanes),),
        multipliers=(lanes,),
        unbuilt=(
            f"{ly.name}: oneAPI builds the {lanes} lanes as the unroll factor of each row loop, and "
            "gives every other float operation its own operator (no ALLOCATION to share them): "
            "the lanes' DSPs are a floor, not the kernel's",
        ),
    )
