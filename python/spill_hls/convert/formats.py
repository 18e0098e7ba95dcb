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
_Q_NAMES = ["AP_RND", "AP_RND_ZERO", "AP_RND_MIN_INF", "AP_RND_INF", "AP_RND_CONV", "AP_TRN", "AP_TRN_ZERO"]
_O_NAMES = ["AP_SAT", "AP_SAT_ZERO", "AP_SAT_SYM", "AP_WRAP", "AP_WRAP_SM"]


def _attr(obj: object, *names: str) -> object:
    for n in names:
        if hasattr(obj, n):
            return getattr(obj, n)
    raise AttributeError(names[0])


def _mode_name(value: object, names: list[str]) -> str:
    if isinstance(value, str):
        return value if value.startswith("AP_") else f"AP_{value}"
    if hasattr(value, "name"):
        n = str(value.name)
        return n if n.startswith("AP_") else f"AP_{n}"
    return names[int(value)]  # numbered as in the vendor's enums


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

    try:
        f = fixed.parse_format(compact)
    except SpillHlsError:
        raise
    except (ValueError, TypeError, RuntimeError) as exc:
        raise SpillHlsError(f"bad precision {text!r}: {str(exc).splitlines()[0]}") from None
    width = int(_attr(f, "W", "width", "w"))
    integer = int(_attr(f, "I", "integer", "i", "int_bits"))
    signed = bool(_attr(f, "signed", "S", "is_signed"))
    quant = _mode_name(_attr(f, "q", "quant", "Q", "q_mode"), _Q_NAMES)
    overflow = _mode_name(_attr(f, "o", "overflow", "O", "o_mode"), _O_NAMES)
    sat_bits = int(_attr(f, "N", "n", "sat_bits"))
    return FormatInfo(compact, width, integer, signed, quant, overflow, sat_bits)


def quantize_raw(values: np.ndarray | list[float], text: str) -> list[int]:
    """Raw integers of `values` in format `text`, via the C++ core."""
    from spill_hls import fixed

    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    return [int(v) for v in np.asarray(fixed.quantize_raw(arr, format_info(text).text)).reshape(-1)]


def raw_to_float(raw: list[int], text: str) -> list[float]:
    """The values raw integers stand for (exact: the widths are at most 53 bits)."""
    f = format_info(text).frac
    return [float(np.ldexp(float(r), -f)) for r in raw]
