"""Memory a run will need, checked before it allocates: one line instead of the kernel's OOM killer.

Linux overcommits, so a batch that needs more than the machine grows by many small allocations
until the OOM killer ends the process (or a neighbour) with no message; a bound on what the run is
about to allocate, against the machine's physical memory, turns that into a refusal.
"""

from __future__ import annotations

import os

from spill_hls.errors import SpillHlsError

#: The share of physical memory one run may plan to use.
SHARE = 0.5


def physical_bytes() -> int:
    """This machine's physical memory (8 GiB where the system does not say)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def check_memory(need: float, what: str, hint: str = "run fewer spills") -> None:
    """Refuse, in one line, a run whose allocation `need` (bytes) exceeds SHARE of the machine."""
    have = physical_bytes()
    if need > SHARE * have:
        raise SpillHlsError(
            f"{what} needs about {need / 2**30:.1f} GiB, more than {SHARE:.0%} of this machine's "
            f"{have / 2**30:.0f} GiB; {hint}"
        )
