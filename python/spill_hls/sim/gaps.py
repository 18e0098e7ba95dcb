"""Beam gaps and glitches in the observed intensity: what a real machine feeds the controller beside
ordinary spills (a monitor that reads no beam for milliseconds, a lost beam, a floor or ceiling
sample), as named stress sequences and as random gaps for the closed loop.

A gap in the loop is a mask on what the controller reads (`spill_hls.loop.run_loop`'s `observed`):
0 while the monitor sees no beam, 1 elsewhere; the spill model itself goes on.
"""

from __future__ import annotations

import numpy as np

#: the stress sequences of `stress_spills`, in order
STRESS = ("gap", "beam-lost", "no-beam", "floor", "zero-once", "ceiling")
#: where the beam comes back after each stress (the first tick of ordinary samples), None if never
RETURNS = {"gap": 200, "beam-lost": None, "no-beam": None, "floor": 51, "zero-once": 301, "ceiling": 101}


def stress_spills(cycles: int, floor: float, ceiling: float) -> np.ndarray:
    """(len(STRESS), cycles) intensity on a steady beam (s = 1): a 10 ms gap (s = 0 on ticks
    100-199), the beam lost at tick 200, no beam at all, one sample at `floor` (tick 50), one s = 0
    (tick 300), one sample at `ceiling` (tick 100)."""
    if cycles < 302:
        raise ValueError(f"the stress spills need at least 302 cycles, got {cycles}")
    s = np.ones((len(STRESS), cycles))
    s[0, 100:200] = 0.0
    s[1, 200:] = 0.0
    s[2, :] = 0.0
    s[3, 50] = floor
    s[4, 300] = 0.0
    s[5, 100] = ceiling
    return s


def random_gaps(spills: int, cycles: int, seed: int, shortest: int = 10, longest: int = 100) -> np.ndarray:
    """(spills, cycles) masks, one gap per spill: a length drawn uniformly in [shortest, longest]
    ticks (1-10 ms by default), starting at a tick drawn uniformly so that it ends inside the spill."""
    if not 1 <= shortest <= longest < cycles:
        raise ValueError(f"gap lengths need 1 <= shortest <= longest < cycles, got {shortest}, {longest}")
    rng = np.random.default_rng(seed)
    length = rng.integers(shortest, longest + 1, size=spills)
    start = rng.integers(0, cycles - length + 1)
    ticks = np.arange(cycles)[None, :]
    return ~((ticks >= start[:, None]) & (ticks < (start + length)[:, None])) * 1.0
