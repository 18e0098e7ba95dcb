"""Fixed-point formats and numpy quantisation, bit-exact with Xilinx ap_fixed (and ac_fixed).

The rounding itself lives in the C++ core (cpp/fixed/quantise.hpp); this module parses
format strings such as ``"ap_fixed<16,6,AP_RND,AP_SAT>"`` and moves numpy arrays across.
"""

from __future__ import annotations

import re
from collections.abc import Collection
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

try:  # the quantiser's own extension: loading it loads no emulator (CMakeLists.txt)
    from spill_hls._fixed import fixed as _fx
except ModuleNotFoundError:  # a build of _core alone (tests/test_sanitizers.py makes one): its copy
    from spill_hls._core import fixed as _fx
from spill_hls.errors import SpillHlsError

Q_MODES = ("AP_RND", "AP_RND_ZERO", "AP_RND_MIN_INF", "AP_RND_INF", "AP_RND_CONV", "AP_TRN", "AP_TRN_ZERO")
O_MODES = ("AP_SAT", "AP_SAT_ZERO", "AP_SAT_SYM", "AP_WRAP", "AP_WRAP_SM")
#: Intel/Mentor ac_fixed's modes, numbered as the core's (cpp/fixed/quantise.hpp: QMode, OMode).
AC_Q_MODES = {
    "AC_RND": 0,
    "AC_RND_ZERO": 1,
    "AC_RND_MIN_INF": 2,
    "AC_RND_INF": 3,
    "AC_RND_CONV": 4,
    "AC_TRN": 5,
    "AC_TRN_ZERO": 6,
    "AC_RND_CONV_ODD": 7,
}
AC_O_MODES = {"AC_SAT": 0, "AC_SAT_ZERO": 1, "AC_SAT_SYM": 2, "AC_WRAP": 3}
MAX_WIDTH = int(_fx.MAX_WIDTH)

_TYPE = re.compile(r"^\s*(ap_fixed|ap_ufixed|ap_int|ap_uint|ac_fixed|ac_int)\s*<(.*)>\s*$", re.S)
#: A bool template argument as C++ reads one (ac_fixed's S, ac_int's S).
_BOOLS = {"true": True, "false": False, "1": True, "0": False}
#: An integer template argument: ASCII decimal digits only, no leading zero (C++ reads 020 as octal
#: 16, and Unicode digits are not C++ at all), at most 9 digits (every bound below is far smaller).
_INT = re.compile(r"[+-]?(?:0|[1-9][0-9]{0,8})", re.ASCII)


class FixedFormatError(SpillHlsError, ValueError):
    """A fixed-point format string that is malformed or unsupported."""


def _shown(text: str, limit: int = 60) -> str:
    """`text` quoted for a message, cut at `limit` characters (L8: a 900 KB precision string made
    a 900 KB error line)."""
    text = str(text)
    return repr(text) if len(text) <= limit else f"{text[:limit]!r}... ({len(text)} characters)"


@dataclass(frozen=True)
class Format:
    """An ap_fixed / ap_ufixed format (value = raw * 2**-(W - I), then modes q, o and n), or an
    ac_fixed<W,I,S,Q,O> one (`family` "ac": modes spelled AC_*, no N)."""

    W: int
    I: int  # noqa: E741 - the vendor's name
    signed: bool = True
    q: str = "AP_TRN"
    o: str = "AP_WRAP"
    n: int = 0
    family: str = "ap"

    def __post_init__(self) -> None:
        if self.family == "ac":
            if self.q not in AC_Q_MODES:
                raise FixedFormatError(f"unknown ac_fixed quantisation mode {_shown(self.q, 20)}")
            if self.o not in AC_O_MODES:
                raise FixedFormatError(f"unknown ac_fixed overflow mode {_shown(self.o, 20)}")
            if self.n != 0:
                raise FixedFormatError("ac_fixed has no saturation-bits parameter N")
        elif self.family != "ap":
            raise FixedFormatError(f"unknown type family {_shown(self.family, 20)} (ap or ac)")
        else:
            if self.q not in Q_MODES:
                raise FixedFormatError(f"unknown quantisation mode {_shown(self.q, 20)}")
            if self.o not in O_MODES:
                raise FixedFormatError(f"unknown overflow mode {_shown(self.o, 20)}")
        why = _fx.format_error(self.spec)
        if why is not None:
            raise FixedFormatError(f"{self}: {why}")

    @property
    def F(self) -> int:  # noqa: N802 - the vendor's name
        """Fractional bits W - I (may be negative)."""
        return self.W - self.I

    @property
    def spec(self) -> tuple[int, int, bool, int, int, int]:
        """The tuple the C++ core takes: (W, I, signed, q, o, N) with the vendor's numbering."""
        if self.family == "ac":
            return (self.W, self.I, self.signed, AC_Q_MODES[self.q], AC_O_MODES[self.o], 0)
        return (self.W, self.I, self.signed, Q_MODES.index(self.q), O_MODES.index(self.o), self.n)

    @property
    def lsb(self) -> float:
        """Value of one raw step, 2**-F."""
        return float(2.0**-self.F)

    @property
    def raw_min(self) -> int:
        return -(1 << (self.W - 1)) if self.signed else 0

    @property
    def raw_max(self) -> int:
        return (1 << (self.W - 1)) - 1 if self.signed else (1 << self.W) - 1

    @property
    def min(self) -> float:
        """Smallest value the type holds (AP_SAT_SYM never produces it from a conversion)."""
        return float(self.raw_min * 2.0**-self.F)

    @property
    def max(self) -> float:
        """Largest value the type holds."""
        return float(self.raw_max * 2.0**-self.F)

    def __str__(self) -> str:
        """The canonical C++ spelling: ap_fixed/ap_ufixed with trailing default parameters
        (AP_TRN, AP_WRAP, 0) left out, so that one value has one spelling; ac_fixed<W,I,S,Q,O>
        likewise (defaults true, AC_TRN, AC_WRAP)."""
        if self.family == "ac":
            acp = [str(self.W), str(self.I), "true" if self.signed else "false", self.q, self.o]
            while len(acp) > 2 and acp[-1] == ("true", "AC_TRN", "AC_WRAP")[len(acp) - 3]:
                acp.pop()
            return f"ac_fixed<{','.join(acp)}>"
        base = "ap_fixed" if self.signed else "ap_ufixed"
        params = [str(self.W), str(self.I), self.q, self.o, str(self.n)]
        while len(params) > 2 and params[-1] == ("AP_TRN", "AP_WRAP", "0")[len(params) - 3]:
            params.pop()
        return f"{base}<{','.join(params)}>"


def parse_format(text: str | Format) -> Format:
    """Parse a C++ type spelling: ap_fixed / ap_ufixed with 2 to 5 parameters, or ap_int<W> /
    ap_uint<W> (integers: truncation toward zero, wrap-around); ac_fixed<W,I[,S[,Q[,O]]]> or
    ac_int<W[,S]>; spaces allowed."""
    if isinstance(text, Format):
        return text
    return _parse(str(text))


@lru_cache(maxsize=256)
def _parse(text: str) -> Format:
    m = _TYPE.match(text)
    if not m:
        raise FixedFormatError(
            f"not a fixed-point type: {_shown(text)} (expected e.g. 'ap_fixed<16,6,AP_RND,AP_SAT>')"
        )
    kind, params = m.group(1), [p.strip() for p in m.group(2).split(",")]
    if kind in ("ac_fixed", "ac_int"):
        return _parse_ac(text, kind, params)
    if kind in ("ap_int", "ap_uint"):
        if len(params) != 1:
            raise FixedFormatError(f"{_shown(text)}: {kind} takes one integer parameter, the width")
        w = _literal(text, "W", params[0])
        return _make(text, w, w, kind == "ap_int", "AP_TRN_ZERO", "AP_WRAP", 0)
    if not 2 <= len(params) <= 5:
        raise FixedFormatError(f"{_shown(text)}: {kind} takes 2 to 5 parameters, got {len(params)}")
    w, i = (_literal(text, name, p) for name, p in zip(("W", "I"), params[:2], strict=True))
    q = params[2] if len(params) > 2 else "AP_TRN"
    o = params[3] if len(params) > 3 else "AP_WRAP"
    _check_modes(text, q, o, Q_MODES, O_MODES)
    n = _literal(text, "N", params[4]) if len(params) > 4 else 0
    return _make(text, w, i, kind == "ap_fixed", q, o, n)


def _parse_ac(text: str, kind: str, params: list[str]) -> Format:
    """ac_fixed<W, I, S = true, Q = AC_TRN, O = AC_WRAP> or ac_int<W, S = true> (an integer:
    value = raw; unlike ap_int, a double converts to it by floor, not toward zero, then wraps:
    the vendor's ac_int, checked in tests/test_fixed_ac_vendor.py)."""
    top = 2 if kind == "ac_int" else 5
    low = 1 if kind == "ac_int" else 2
    if not low <= len(params) <= top:
        raise FixedFormatError(f"{_shown(text)}: {kind} takes {low} to {top} parameters, got {len(params)}")
    w = _literal(text, "W", params[0])
    if kind == "ac_int":
        signed = _bool(text, params[1]) if len(params) > 1 else True
        return _make(text, w, w, signed, "AC_TRN", "AC_WRAP", 0, "ac")
    i = _literal(text, "I", params[1])
    signed = _bool(text, params[2]) if len(params) > 2 else True
    q = params[3] if len(params) > 3 else "AC_TRN"
    o = params[4] if len(params) > 4 else "AC_WRAP"
    _check_modes(text, q, o, AC_Q_MODES, AC_O_MODES)
    return _make(text, w, i, signed, q, o, 0, "ac")


def _check_modes(text: str, q: str, o: str, q_modes: Collection[str], o_modes: Collection[str]) -> None:
    """Refuse, in one line, a quantisation or overflow mode the family does not have."""
    for kind, mode, known in (("quantisation", q, q_modes), ("overflow", o, o_modes)):
        if mode not in known:
            raise FixedFormatError(
                f"{_shown(text)}: unknown {kind} mode {_shown(mode, 20)} (one of {', '.join(known)})"
            )


def _bool(text: str, p: str) -> bool:
    if p not in _BOOLS:
        raise FixedFormatError(f"{_shown(text)}: the signedness S must be true or false, got {p[:20]!r}")
    return _BOOLS[p]


def _literal(text: str, name: str, p: str) -> int:
    """A template argument's value; refuses what C++ would read otherwise or not at all."""
    if _INT.fullmatch(p):
        return int(p)
    shown = p if len(p) <= 20 else p[:20] + "..."
    if re.fullmatch(r"[+-]?0[0-9]+", p, re.ASCII):
        why = "a leading zero makes it octal in C++; write it without"
    elif re.fullmatch(r"[+-]?[0-9]+", p, re.ASCII):
        why = "out of range"
    else:
        why = "ASCII decimal digits only"
    raise FixedFormatError(f"{_shown(text)}: {name} must be an integer literal, got {shown!r} ({why})")


def _make(text: str, w: int, i: int, signed: bool, q: str, o: str, n: int, family: str = "ap") -> Format:
    if family == "ac":
        spec = (w, i, signed, AC_Q_MODES[q], AC_O_MODES[o], 0)
    else:
        spec = (w, i, signed, Q_MODES.index(q), O_MODES.index(o), n)
    why = _fx.format_error(spec)
    if why is not None:
        raise FixedFormatError(f"{_shown(text)}: {why}")
    return Format(w, i, signed, q, o, n, family)


def _raw_array(raw: np.ndarray | tuple[np.ndarray, np.ndarray], fmt: Format) -> np.ndarray:
    """The core's raw result (int64 for W <= 64, else (lo, hi) halves) as the API's dtype."""
    if not isinstance(raw, tuple):
        return raw.view(np.uint64) if fmt.W == 64 and not fmt.signed else raw
    lo, hi = raw
    if fmt.W <= 63 or (fmt.W == 64 and fmt.signed):
        return lo.view(np.int64)
    if fmt.W == 64:
        return lo
    out = np.empty(lo.shape, dtype=object)
    for idx, (a, b) in enumerate(zip(lo.ravel().tolist(), hi.ravel().tolist(), strict=True)):
        out.flat[idx] = (int(b) << 64) | int(a)
    return out


#: Integers up to this magnitude are exactly doubles; larger ones would be rounded on the way in.
_EXACT_INT = 1 << 53


def _doubles(x: np.typing.ArrayLike) -> np.ndarray:
    """x as a C-contiguous float64 array (no copy when it already is one), refusing what would
    convert silently but wrongly: masked arrays (the mask would be ignored), complex, datetime,
    structured or None values, and integers beyond 2^53 (rounded through double)."""
    if isinstance(x, np.ma.MaskedArray):
        raise TypeError(
            "quantize: a masked array's mask would be ignored; pass x.filled(v) or x.compressed()"
        )
    a = np.asarray(x)
    kind = a.dtype.kind
    if kind in "cMmV":  # complex, datetime, timedelta, structured (strings are parsed as numbers)
        raise TypeError(f"quantize: values of dtype {a.dtype} are not real numbers")
    if kind == "O" and any(v is None or isinstance(v, complex) for v in a.flat):
        raise TypeError("quantize: None or complex values in an object array")
    if kind in "iu" and a.size and (int(a.max()) > _EXACT_INT or int(a.min()) < -_EXACT_INT):
        raise ValueError("quantize: integers beyond 2^53 are not exactly doubles; convert them explicitly")
    return np.ascontiguousarray(a, dtype=np.float64)  # numpy's MemoryError if it cannot be held


def _raws(raw: np.typing.ArrayLike, fmt: Format, what: str) -> np.ndarray:
    """Raw words of `fmt` (W <= 64) as int64; refuses non-integers and words with more than W
    bits (which would wrap silently)."""
    a = np.asarray(raw)
    if a.dtype.kind == "O":
        if not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in a.flat):
            raise TypeError(f"{what}: raw words must be integers")
        a = np.array([int(v) for v in a.flat], dtype=object).reshape(a.shape)
    elif a.dtype.kind == "f":
        if a.size and not bool(np.all(np.isfinite(a) & (a == np.floor(a)))):
            raise TypeError(f"{what}: raw words must be integers, got non-integral floats")
    elif a.dtype.kind not in "iub":
        raise TypeError(f"{what}: raw words must be integers, got dtype {a.dtype}")
    if fmt.W > 64:
        raise ValueError(f"{what}: formats wider than 64 bits are not supported here")
    if a.size and not (fmt.W == 64 and a.dtype.kind in "iu"):  # 64-bit words: any bit pattern
        # a word is the format's integer or its W-bit two's-complement pattern; more bits would wrap
        lo, hi = -(1 << (fmt.W - 1)), (1 << fmt.W) - 1
        if int(a.min()) < lo or int(a.max()) > hi:
            raise ValueError(f"{what}: raw words outside [{lo}, {hi}], more than the {fmt.W} bits of {fmt}")
    if a.dtype.kind == "O":
        words = [v - (1 << 64) if v >= 1 << 63 else v for v in a.flat]
        return np.array(words, dtype=np.int64).reshape(a.shape)
    return np.ascontiguousarray(a).astype(np.int64)


def quantize(x: np.typing.ArrayLike, fmt: str | Format) -> np.ndarray:
    """The values that ``fmt`` represents for each double of x (a new float64 array, same shape;
    a C-contiguous float64 input is read in place, without a copy).

    Exact: the double's own value is quantised (no intermediate rounding); the result is the
    nearest double to the fixed value (exact for W <= 53). NaN gives 0; +-inf saturates in the
    AP_SAT* modes and wraps as +-2**1024 (raw 0 for most formats) in the AP_WRAP* modes.
    Formats with W <= 53 and |F| <= 1022 take a fast path (bit-identical; tests/test_fixed_fast.py).
    """
    f = parse_format(fmt)
    return _fx.quantize(_doubles(x), f.spec)


def quantize_raw(x: np.typing.ArrayLike, fmt: str | Format) -> np.ndarray:
    """The raw integers of ``fmt`` for each double of x: int64 (uint64 for a 64-bit unsigned
    format; an object array of Python ints for W > 64)."""
    f = parse_format(fmt)
    return _raw_array(_fx.quantize_raw(_doubles(x), f.spec), f)


def convert_raw(raw: np.typing.ArrayLike, src: str | Format, dst: str | Format) -> np.ndarray:
    """Fixed-to-fixed assignment (``dst y = x``) of raw integers of ``src`` (W <= 64)."""
    s, d = parse_format(src), parse_format(dst)
    return _raw_array(_fx.convert_raw(_raws(raw, s, "convert_raw"), s.spec, d.spec), d)


def raw_to_float(raw: np.typing.ArrayLike, fmt: str | Format) -> np.ndarray:
    """The value of raw integers of ``fmt`` (W <= 64) as the nearest doubles."""
    f = parse_format(fmt)
    return _fx.raw_to_double(_raws(raw, f, "raw_to_float"), f.spec)
