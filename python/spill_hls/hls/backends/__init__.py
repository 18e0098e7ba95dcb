"""The backends, one unit each: a folder with its types header (spill_types.h.j2), pragma header
(spill_pragmas.h), build templates, parts/ (what differs between the backends inside the shared
templates of hls_templates/, which include parts/NAME.j2 and find this backend's) and the schedule
it builds every op with. BACKEND_UNITS maps ir.json's target.backend to it."""

from __future__ import annotations

from spill_hls.errors import SpillHlsError
from spill_hls.hls.backends.base import Backend, Schedule, Unroll
from spill_hls.hls.backends.oneapi import ONEAPI
from spill_hls.hls.backends.rtl import RTL
from spill_hls.hls.backends.vitis import VITIS

BACKEND_UNITS: dict[str, Backend] = {b.name: b for b in (VITIS, ONEAPI, RTL)}


def backend_unit(name: str) -> Backend:
    """The backend of ir.json's `target.backend`."""
    if name not in BACKEND_UNITS:
        raise SpillHlsError(f"unknown backend {name!r} (known: {', '.join(BACKEND_UNITS)})")
    return BACKEND_UNITS[name]


__all__ = ["BACKEND_UNITS", "Backend", "Schedule", "Unroll", "backend_unit"]
