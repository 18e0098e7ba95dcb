"""How the Vitis backend builds pid (what kernels.h's pragmas read)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule
from spill_hls.ir.ops.pid import PID


def schedule(ly: PID) -> Schedule:
    """The function's PIPELINE II is the whole schedule: pid has no product loop."""
    return Schedule()
