"""What the oneAPI backend says it does not build as asked (the estimate states each note)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule
from spill_hls.ir.ops.base import Op


def built_note(ly: Op, label: str, reuse: int, products: int, asked: int, built: int) -> tuple[str, ...]:
    """The note for a product whose loops build fewer multipliers than its reuse factor asks."""
    if built == asked:
        return ()
    return (
        f"{ly.name} ({label}): reuse factor {reuse} asks {asked} multipliers; oneAPI unrolls its "
        f"loops by divisors of their trip counts: {built} multiplier{'s' if built > 1 else ''} over "
        f"{products // built} cycles",
    )


def no_loops(ly: Op) -> Schedule:
    """An op without a product loop to roll: the reuse factor (a Vitis pipeline interval) is not built."""
    if ly.reuse_factor == 1:
        return Schedule()
    return Schedule(
        unbuilt=(
            f"{ly.name}: reuse factor {ly.reuse_factor} not built: oneAPI has no loop in a {ly.op} "
            "to pipeline (it runs once a tick, at its own latency)",
        )
    )
