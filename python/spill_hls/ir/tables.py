"""Sigmoid and tanh tables, computed once here; the weights header and the emulator read the same numbers.

A table of N = 2^n entries spans [-R, R) with R = 2^r (step 2R/N). The index of an input x is
the raw integer of ap_ufixed<n, r+1, Q, AP_SAT>(x + R), i.e. (x + R) / step rounded (Q) and
clamped to [0, N-1] by the type itself, so hardware and emulator need no arithmetic of their own:
- "round" (default): Q = AP_RND, entry i = f(-R + i*step): the bin of entry i is centred on it.
- "centre": Q = AP_TRN, entry i = f(-R + (i + 1/2)*step): truncated index, value at the bin centre.
- "left": Q = AP_TRN, entry i = f(-R + i*step): hls4ml's left-edge tables, for comparison only.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from spill_hls.errors import SpillHlsError
from spill_hls.ir import INDEXING, Const, Table, index_precision
from spill_hls.ir.precision import Precision

FUNCTIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "sigmoid": lambda x: 1.0 / (1.0 + np.exp(-x)),
    "tanh": np.tanh,
}


def sample_points(size: int, range_: float, indexing: str) -> np.ndarray:
    """The inputs whose function values the entries hold."""
    step = 2.0 * range_ / size
    offset = 0.5 if indexing == "centre" else 0.0
    return -range_ + (np.arange(size, dtype=np.float64) + offset) * step


def build_table(
    function: str,
    size: int,
    range_: float,
    indexing: str,
    input_precision: Precision,
    precision: Precision,
) -> Table:
    """The table for `function`, its values quantised to `precision` by the fixed-point core."""
    if function not in FUNCTIONS:
        raise SpillHlsError(f"no table for {function!r} (known: {', '.join(FUNCTIONS)})")
    if indexing not in INDEXING:
        raise SpillHlsError(f"table indexing {indexing!r} (known: {', '.join(INDEXING)})")
    if size < 2 * range_:
        raise SpillHlsError(f"{function} table: size {size} is below 2 * range ({2 * range_:g}); enlarge it")
    src = FUNCTIONS[function](sample_points(size, range_, indexing))
    p = precision
    values = Const(shape=[size], precision=p, source=[float(v) for v in src], raw=p.quantize_raw(src))
    return Table(
        name=function,
        function=function,
        size=size,
        range=float(range_),
        indexing=indexing,
        input_precision=input_precision,
        index_precision=index_precision(size, range_, indexing),
        values=values,
    )
