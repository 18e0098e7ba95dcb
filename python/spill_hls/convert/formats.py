"""Precision strings ("ap_fixed<16,6,AP_RND,AP_SAT>"): validation and the few facts the converter needs.

All parsing and all rounding are spill_hls.fixed's (the C++ core); this module only adapts its
format object to what the converter asks (width, integer bits, signedness, LSB) and turns its
errors into one-line SpillHlsErrors.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from spill_hls.errors import SpillHlsError

#: Constants and the output word fit 53 bits (IR version 1): the testbench and the emulator pass the
#: action through a double exactly, and every constant's value is an exact double too.
MAX_LITERAL_WIDTH = 53


@dataclass(frozen=True)
class FormatInfo:
    text: str  # the precision string, spaces removed (valid C++ as written)
    width: int
    integer: int
    signed: bool
    quant: str  # e.g. "AP_RND"
    overflow: str  # e.g. "AP_SAT"
    sat_bits: int

    @property
    def frac(self) -> int:
        return self.width - self.integer

    @property
    def lsb(self) -> float:
        return float(np.ldexp(1.0, -self.frac))

    @property
    def raw_min(self) -> int:
        return -(1 << (self.width - 1)) if self.signed else 0

    @property
    def raw_max(self) -> int:
        return (1 << (self.width - 1)) - 1 if self.signed else (1 << self.width) - 1

    @property
    def max_value(self) -> float:
        return float(np.ldexp(float(self.raw_max), -self.frac))

    @property
    def min_value(self) -> float:
        return float(np.ldexp(float(self.raw_min), -self.frac))

    @property
    def rounds(self) -> bool:
        return self.quant.startswith("AP_RND")

    @property
    def saturates(self) -> bool:
        return self.overflow.startswith("AP_SAT")

    def with_modes(self, quant: str, overflow: str) -> str:
        """The same width and integer bits with other modes (a new precision string)."""
        base = "ap_fixed" if self.signed else "ap_ufixed"
        return f"{base}<{self.width},{self.integer},{quant},{overflow}>"


_SHAPE = re.compile(r"^(ap_u?fixed)<([^<>]*)>$")

@lru_cache(maxsize=512)
def format_info(text: str) -> FormatInfo:
    """Validate a precision string with spill_hls.fixed and return its facts; one-line error if bad."""
    if not isinstance(text, str):
        raise SpillHlsError(f"precision must be a string like 'ap_fixed<16,6>', got {text!r}")
    compact = "".join(text.split())
    if not _SHAPE.match(compact):
        raise SpillHlsError(
            f"malformed precision {text!r} (expected ap_fixed<W,I[,Q[,O[,N]]]> or ap_ufixed<...>)"
        )
    from spill_hls import fixed  # the C++ core's parser: one source of truth for format strings

    f = fixed.parse_format(compact)  # FixedFormatError is a SpillHlsError: one line
    return FormatInfo(compact, f.W, f.I, f.signed, f.q, f.o, f.n)


def quantize_raw(values: np.ndarray | list[float], text: str) -> list[int]:
    """Raw integers of `values` in format `text`, via the C++ core."""
    from spill_hls import fixed

    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    return [int(v) for v in np.asarray(fixed.quantize_raw(arr, format_info(text).text)).reshape(-1)]


def raw_to_float(raw: list[int], text: str) -> list[float]:
    """The values raw integers stand for (exact: the widths are at most 53 bits)."""
    from spill_hls import fixed

    return [float(v) for v in fixed.raw_to_float(np.asarray(raw, dtype=np.int64), format_info(text).text)]
