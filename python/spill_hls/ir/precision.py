"""Precision: the one typed fixed-point type of the IR ("ap_fixed<16,6,AP_RND,AP_SAT>").

It wraps spill_hls.fixed.Format (the C++ core's parser and rounding): parsed once, compared by
value (``ap_fixed<16,6,AP_RND,AP_SAT,0> == ap_fixed<16,6,AP_RND,AP_SAT>``) and rendered in the
one canonical spelling of ``str(Format)``, which is valid C++ and is all that reaches a generated
file. On top of the core's own limits it refuses, naming the limit, what the emulator and the
generated kernels cannot carry (convert/IR.md, section 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from spill_hls.errors import SpillHlsError
from spill_hls.fixed import FixedFormatError, Format, parse_format, quantize_raw, raw_to_float

#: Every tensor and accumulator of the datapath fits 64 bits (the emulator's words are int64).
MAX_WIDTH = 64
#: Constants and the output word fit 53 bits (IR version 1): the testbench and the emulator pass the
#: action through a double exactly, and every constant's value is an exact double too.
MAX_LITERAL_WIDTH = 53
#: Integer and fraction bits within +-60: the sum of any two IR values (and of a value and a table's
#: range or the input's offset of 1) is then exact in the emulator's 126-bit intermediates.
MAX_EXPONENT = 60


@dataclass(frozen=True)
class Precision:
    """A signed or unsigned ap_fixed type of the IR; ``str()`` is its canonical C++ spelling."""

    format: Format

    @staticmethod
    def parse(text: str | Precision) -> Precision:
        """Parse a precision (ap_fixed / ap_ufixed, 2 to 5 parameters); one-line SpillHlsError if bad."""
        if isinstance(text, Precision):
            return text
        if not isinstance(text, str):
            shown = repr(text) if len(repr(text)) <= 40 else type(text).__name__
            raise SpillHlsError(f"precision must be a string like 'ap_fixed<16,6>', got {shown}")
        return _parse(text)

    # ----- facts, all from the core's Format
    @property
    def width(self) -> int:
        return self.format.W

    @property
    def integer(self) -> int:
        return self.format.I

    @property
    def frac(self) -> int:
        return self.format.F

    @property
    def signed(self) -> bool:
        return self.format.signed

    @property
    def quant(self) -> str:
        return self.format.q

    @property
    def overflow(self) -> str:
        return self.format.o

    @property
    def lsb(self) -> float:
        return self.format.lsb

    @property
    def raw_min(self) -> int:
        return self.format.raw_min

    @property
    def raw_max(self) -> int:
        return self.format.raw_max

    @property
    def min_value(self) -> float:
        return self.format.min

    @property
    def max_value(self) -> float:
        return self.format.max

    @property
    def rounds(self) -> bool:
        return self.quant.startswith("AP_RND")

    @property
    def saturates(self) -> bool:
        return self.overflow.startswith("AP_SAT")

    def with_modes(self, quant: str, overflow: str) -> Precision:
        """The same width and integer bits with other modes (saturation bits 0)."""
        return self.of(self.signed, self.width, self.integer, quant, overflow)

    @staticmethod
    def of(
        signed: bool, width: int, integer: int, quant: str = "AP_TRN", overflow: str = "AP_WRAP"
    ) -> Precision:
        """The precision of these fields, checked as a parsed one is."""
        try:
            return _checked(Format(width, integer, signed, quant, overflow, 0), "")
        except FixedFormatError as exc:
            raise SpillHlsError(f"precision: {exc}") from None

    # ----- raw words (the C++ core's rounding)
    def quantize_raw(self, values: np.ndarray | list[float]) -> list[int]:
        """Raw integers of `values` in this precision."""
        arr = np.asarray(values, dtype=np.float64).reshape(-1)
        return [int(v) for v in np.asarray(quantize_raw(arr, self.format)).reshape(-1)]

    def raw_to_float(self, raw: list[int]) -> list[float]:
        """The values raw integers stand for (exact: IR constants are at most 53 bits)."""
        return [float(v) for v in raw_to_float(np.asarray(raw, dtype=np.int64), self.format)]

    def __str__(self) -> str:
        return str(self.format)

    def __repr__(self) -> str:
        return f"Precision({str(self.format)!r})"


def canonical(text: str | Precision) -> str:
    """The canonical spelling of a precision string (parsed and checked)."""
    return str(Precision.parse(text))


@lru_cache(maxsize=1024)
def _parse(text: str) -> Precision:
    head = text.strip()
    if not (head.startswith("ap_fixed") or head.startswith("ap_ufixed")):
        raise SpillHlsError(
            f"malformed precision {text[:60]!r} (expected ap_fixed<W,I[,Q[,O[,N]]]> or ap_ufixed<...>)"
        )
    return _checked(parse_format(text), text)  # FixedFormatError is a SpillHlsError: one line


def _checked(f: Format, text: str) -> Precision:
    where = repr(text[:60]) if text else str(f)
    if f.W > MAX_WIDTH:
        raise SpillHlsError(f"precision {where}: wider than {MAX_WIDTH} bits (the most a datapath word has)")
    if not (-MAX_EXPONENT <= f.I <= MAX_EXPONENT and -MAX_EXPONENT <= f.F <= MAX_EXPONENT):
        raise SpillHlsError(
            f"precision {where}: integer bits {f.I} and fraction bits {f.F} must lie within "
            f"+-{MAX_EXPONENT} (the emulator's exact 126-bit intermediates)"
        )
    return Precision(f)
