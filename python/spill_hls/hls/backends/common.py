"""What the backends share: the templates every project renders, and the observer's lanes."""

from __future__ import annotations

from spill_hls.hls.backends.base import Unroll

#: The files every backend renders between its types header and its build, (template, written).
COMMON_FILES = (
    ("firmware/parameters.h.j2", "firmware/parameters.h"),
    ("firmware/weights.h.j2", "firmware/weights.h"),
    ("firmware/controller.h.j2", "firmware/controller.h"),
    ("firmware/controller.cpp.j2", "firmware/controller.cpp"),
    ("tb/testbench.cpp.j2", "tb/testbench.cpp"),
)


def lanes_unroll(lanes: int) -> Unroll:
    """The observer's float multiply-add lanes: the unroll factor of its bank's and transit
    filter's row loops (spill_observer.h's SPILL_UNROLL(C::lanes) lines)."""
    return Unroll("lanes", lanes, "float multiply-add lanes on the observer's row loops")
