"""The named spill sets: disjoint, fixed seed ranges, so "unseen spills" is true by construction.

| set        | seeds                          | capacity  |
|------------|--------------------------------|-----------|
| training   | 0 .. n-1 (nested: first n)     | 500,000   |
| validation | 500,000 .. 500,000 + n - 1     | 500,000   |
| evaluation | 1,000,000 .. 1,000,000 + n - 1 | 1,000     |

The evaluation set is the fixed 1000 spills 1,000,000 .. 1,000,999 (n < 1000 takes its first n).
"""

from __future__ import annotations

TRAINING_START, TRAINING_CAPACITY = 0, 500_000
VALIDATION_START, VALIDATION_CAPACITY = 500_000, 500_000
EVALUATION_START, EVALUATION_CAPACITY = 1_000_000, 1_000
#: the spills a machine delivers in `experiment adaptation`: 1000 per machine, machines 0..999
ADAPTATION_START, ADAPTATION_PER_MACHINE, ADAPTATION_MACHINES = 2_000_000, 1_000, 1_000


def _range(name: str, start: int, capacity: int, n: int) -> list[int]:
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= capacity:
        raise ValueError(f"{name} set size must be an integer in [1, {capacity:,}], got {n!r}")
    return list(range(start, start + n))


def training_seeds(n: int) -> list[int]:
    """The first n training spills (a set of 10 is contained in the set of 100, and so on)."""
    return _range("training", TRAINING_START, TRAINING_CAPACITY, n)


def validation_seeds(n: int) -> list[int]:
    """The first n validation spills (for early stopping and model selection)."""
    return _range("validation", VALIDATION_START, VALIDATION_CAPACITY, n)


def evaluation_seeds(n: int = EVALUATION_CAPACITY) -> list[int]:
    """The fixed evaluation set of 1000 unseen spills (or its first n)."""
    return _range("evaluation", EVALUATION_START, EVALUATION_CAPACITY, n)


def adaptation_seeds(machine: int, n: int) -> list[int]:
    """The first n spills machine number `machine` delivers in the adaptation loop (disjoint from
    every other set and from every other machine's)."""
    if isinstance(machine, bool) or not isinstance(machine, int) or not 0 <= machine < ADAPTATION_MACHINES:
        raise ValueError(
            f"adaptation machine must be an integer in [0, {ADAPTATION_MACHINES}), got {machine!r}"
        )
    start = ADAPTATION_START + machine * ADAPTATION_PER_MACHINE
    return _range("adaptation", start, ADAPTATION_PER_MACHINE, n)
