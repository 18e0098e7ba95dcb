"""How the Vitis backend builds clip (what kernels.h's pragmas read)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule
from spill_hls.ir.ops.clip import Clip


def schedule(ly: Clip) -> Schedule:
    """The function's PIPELINE II is the whole schedule: clip has no product loop."""
    return Schedule()
