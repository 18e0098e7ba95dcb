"""Precision: the one typed fixed-point type of the IR ("ap_fixed<16,6,AP_RND,AP_SAT>").

A precision is of the ap family (AMD/Xilinx ap_fixed, the Vitis backend) or the ac family (Intel
ac_fixed, the oneAPI backend); one IR holds one family. The modes the two share (every ap mode but
AP_WRAP_SM, every ac mode but AC_RND_CONV_ODD) round and overflow alike, so `in_family` translates
a precision exactly: the same words, the other spelling.

It wraps spill_hls.fixed.Format (the C++ core's parser and rounding): parsed once, compared by
value (``ap_fixed<16,6,AP_RND,AP_SAT,0> == ap_fixed<16,6,AP_RND,AP_SAT>``) and rendered in the
one canonical spelling of ``str(Format)``, which is valid C++ and is all that reaches a generated
file. On top of the core's own limits it refuses, naming the limit, what the emulator and the
generated kernels cannot carry (convert/IR.md, section 1).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from spill_hls.errors import SpillHlsError
from spill_hls.fixed import (
    AC_O_MODES,
    AC_Q_MODES,
    O_MODES,
    Q_MODES,
    FixedFormatError,
    Format,
    parse_format,
    quantize_raw,
    raw_to_float,
)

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
    """A signed or unsigned ap_fixed or ac_fixed type of the IR; ``str()`` is its canonical C++ spelling."""

    format: Format

    @staticmethod
    def parse(text: str | Precision) -> Precision:
        """Parse a precision (ap_fixed / ap_ufixed, 2 to 5 parameters, or ac_fixed, 2 to 5); one-line
        SpillHlsError if bad."""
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
    def family(self) -> str:
        """ "ap" (ap_fixed, Vitis) or "ac" (ac_fixed, oneAPI)."""
        return self.format.family

    @property
    def rounds(self) -> bool:
        return self.quant[3:].startswith("RND")

    @property
    def saturates(self) -> bool:
        return self.overflow[3:].startswith("SAT")

    def with_modes(self, quant: str, overflow: str) -> Precision:
        """The same width and integer bits with other modes (saturation bits 0), in this family."""
        return self.of(self.signed, self.width, self.integer, quant, overflow, family=self.family)

    def in_family(self, family: str) -> Precision:
        """This precision spelled in `family` (same words); one-line refusal for a mode it lacks."""
        if family == self.family:
            return self
        if self.format.n:
            raise SpillHlsError(f"precision {self}: ac_fixed has no saturation bits (N = {self.format.n})")
        return self.of(self.signed, self.width, self.integer, self.quant, self.overflow, family=family)

    @staticmethod
    def of(
        signed: bool,
        width: int,
        integer: int,
        quant: str = "AP_TRN",
        overflow: str = "AP_WRAP",
        family: str = "ap",
    ) -> Precision:
        """The precision of these fields, checked as a parsed one is; the modes may be spelled in
        either family (AP_RND or AC_RND) and are spelled in `family`'s."""
        if family not in FAMILIES:
            raise SpillHlsError(f"unknown precision family {str(family)[:20]!r} (ap or ac)")
        q, o = (_mode(m, family) for m in (quant, overflow))
        try:
            return _checked(Format(width, integer, signed, q, o, 0, family), "")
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


#: The two families and their C++ prefixes (and the backend whose vendor defines them).
FAMILIES = {"ap": "AP_", "ac": "AC_"}


def _mode(mode: str, family: str) -> str:
    """A quantisation or overflow mode spelled in `family` (AP_RND <-> AC_RND); refuses one it lacks."""
    want = f"{FAMILIES[family]}{mode[3:]}"
    if mode[:3] not in FAMILIES.values() or want not in _MODES[family]:
        raise SpillHlsError(f"precision: {mode[:20]!r} has no counterpart in the {family}_fixed types")
    return want


_MODES = {"ap": set(Q_MODES) | set(O_MODES), "ac": set(AC_Q_MODES) | set(AC_O_MODES)}


def common_family(precisions: Sequence[Precision], what: str) -> str:
    """The one family of `precisions` ("ap" if empty); one-line refusal if they mix families."""
    fams = {p.family for p in precisions}
    if len(fams) > 1:
        raise SpillHlsError(
            f"{what} mixes ap_fixed and ac_fixed precisions: one project holds one family "
            "(ap_fixed for --backend vitis, ac_fixed for --backend oneapi)"
        )
    return fams.pop() if fams else "ap"


def canonical(text: str | Precision) -> str:
    """The canonical spelling of a precision string (parsed and checked)."""
    return str(Precision.parse(text))


@lru_cache(maxsize=1024)
def _parse(text: str) -> Precision:
    head = text.strip()
    if not head.startswith(("ap_fixed", "ap_ufixed", "ac_fixed")):
        raise SpillHlsError(
            f"malformed precision {text[:60]!r} (expected ap_fixed<W,I[,Q[,O[,N]]]>, ap_ufixed<...> "
            "or ac_fixed<W,I[,S[,Q[,O]]]>)"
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
