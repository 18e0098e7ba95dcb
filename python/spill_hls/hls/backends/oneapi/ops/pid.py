"""How the oneAPI backend builds pid (its loops' #pragma unroll factors)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule
from spill_hls.hls.backends.oneapi.notes import no_loops
from spill_hls.ir.ops.pid import PID


def schedule(ly: PID) -> Schedule:
    return no_loops(ly)
