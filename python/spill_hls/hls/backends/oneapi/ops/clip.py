"""How the oneAPI backend builds clip (its loops' #pragma unroll factors)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule
from spill_hls.hls.backends.oneapi.notes import no_loops
from spill_hls.ir.ops.clip import Clip


def schedule(ly: Clip) -> Schedule:
    return no_loops(ly)
