"""The IR's plain parts (constants, tensors, tables, output, target) and its typed loader.

Every part is a keyword-only dataclass whose precision fields hold a typed `Precision`
(`spill_hls.ir.precision`): whatever spelling a caller or an ir.json gives is parsed once, two
spellings of one type compare equal, and the JSON form is the one canonical spelling. `build` turns a JSON
mapping into a part field by field, checking each value against the field's type, so a tampered
ir.json gets one `IR: ...` line naming the field instead of a traceback.
"""

from __future__ import annotations

import math
import types
import typing
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Literal, TypeVar

from spill_hls.errors import SpillHlsError
from spill_hls.ir.precision import MAX_LITERAL_WIDTH, Precision

TICK_US = 100.0
ROLES = ("input", "activation", "state", "output")
ACTIVATIONS = ("linear", "relu")
INDEXING = ("round", "centre", "left")
FUNCTIONS = ("sigmoid", "tanh")
#: The most values one tensor or table may hold, and the largest dimension or reuse factor: far
#: beyond any controller here, and small enough that every size is a C++ int and fits memory.
MAX_SIZE = 1 << 20
MAX_REUSE = (1 << 31) - 1  # a C++ int in the generated configuration structs


class IRError(SpillHlsError):
    """An IR (built or read from ir.json) that the backends could not execute as documented."""


def check(cond: bool, msg: str) -> None:
    if not cond:
        raise IRError(f"IR: {msg}")


class Part:
    """A dataclass of the IR whose PRECISIONS fields are parsed into Precision (a string is accepted)."""

    PRECISIONS: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        for k in self.PRECISIONS:
            v = getattr(self, k)
            if v is not None and not isinstance(v, Precision):  # ir.json's text (or a wrong type: refused)
                object.__setattr__(self, k, Precision.parse(v))


@dataclass(kw_only=True)
class Const(Part):
    """A constant array (row-major): the model's float values and their raw integers at `precision`."""

    PRECISIONS = ("precision",)
    shape: list[int]
    precision: Precision
    source: list[float]
    raw: list[int]

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def check(self, shape: list[int], where: str) -> None:
        check(list(self.shape) == list(shape), f"{where}: shape {self.shape}, expected {shape}")
        check(
            len(self.raw) == self.size and len(self.source) == self.size,
            f"{where}: {len(self.raw)} values for shape {self.shape}",
        )
        f = self.precision
        check(
            f.width <= MAX_LITERAL_WIDTH, f"{where}: {self.precision} is wider than {MAX_LITERAL_WIDTH} bits"
        )
        check(
            all(f.raw_min <= r <= f.raw_max for r in self.raw), f"{where}: raw value outside {self.precision}"
        )


@dataclass(kw_only=True)
class Tensor(Part):
    """A named variable of the datapath: the error input, a layer result, or persistent state."""

    PRECISIONS = ("precision",)
    name: str
    size: int
    precision: Precision
    role: str


def index_precision(size: int, range_: float, indexing: str, family: str = "ap") -> Precision:
    """A table's index type: ap_ufixed<log2(size), log2(range)+1, AP_RND (round) | AP_TRN, AP_SAT>
    (or the ac_fixed of the same words)."""
    n = size.bit_length() - 1
    r = int(range_).bit_length() - 1
    q = "AP_RND" if indexing == "round" else "AP_TRN"
    return Precision.of(False, n, r + 1, q, "AP_SAT", family=family)


@dataclass(kw_only=True)
class Table(Part):
    """f(x) sampled at `size` points over [-range, range); index = raw(index_precision(x + range))."""

    PRECISIONS = ("input_precision", "index_precision")
    name: str
    function: str  # "sigmoid" | "tanh"
    size: int  # a power of two
    range: float  # a power of two >= 1
    indexing: str  # "round" (grid points, rounded index) | "centre" | "left"
    input_precision: Precision
    index_precision: Precision  # index_precision(size, range, indexing)
    values: Const

    def check(self) -> None:
        w = f"table {self.name}"
        check(self.function in FUNCTIONS, f"{w}: function {self.function!r}")
        check(
            2 <= self.size <= MAX_SIZE and self.size & (self.size - 1) == 0,
            f"{w}: size {self.size} not a power of two in [2, {MAX_SIZE}]",
        )
        r = int(self.range)
        check(
            self.range == r and r >= 1 and r & (r - 1) == 0,
            f"{w}: range {self.range:g} not a power of two >= 1",
        )
        check(self.size >= 2 * r, f"{w}: size {self.size} below 2 * range")
        check(self.indexing in INDEXING, f"{w}: indexing {self.indexing!r}")
        self.values.check([self.size], w)
        want = index_precision(self.size, self.range, self.indexing, self.input_precision.family)
        check(
            self.index_precision == want,
            f"{w}: index precision {self.index_precision}, expected {want} "
            f"for {self.size} entries over +-{r} indexed by {self.indexing}",
        )


@dataclass(kw_only=True)
class Output(Part):
    """action = out(clamp(source, -bound, bound)); bound = min(clip, 80 A) truncated into `precision`."""

    PRECISIONS = ("precision",)
    source: str
    precision: Precision
    bound: float
    bound_raw: int
    feedback: str | None = None  # state tensor that receives the action (GRU's previous action)


#: The clock period's bounds in ns: 0.5 ns (2 GHz) is beyond any FPGA fabric, and the estimator's
#: cost grows with the number of cycles an operation spans. convert and the IR loader share them.
CLOCK_MIN_NS, CLOCK_MAX_NS = 0.5, 1000.0


#: The backends and the precision family each one's types are of.
BACKENDS = {"vitis": "ap", "oneapi": "ac", "rtl": "ap"}


@dataclass(kw_only=True)
class Target:
    part: str
    clock_period_ns: float
    top: str = "spill_controller"
    tick_us: float = TICK_US
    backend: str = "vitis"  # "vitis" (ap_fixed, Vitis HLS) | "oneapi" (ac_fixed, Intel oneAPI)


# ----- the typed loader
T = TypeVar("T")
_MAX_INT = 1 << 63


def build(cls: type[T], d: Any, where: str) -> T:
    """`cls` from a JSON mapping: every field present and of its declared type. A field missing
    from ir.json is refused by name, never defaulted: convert writes every one, so a missing one
    is an edit, and a default (a GRU's tables, its W_hh reuse) would change the design silently."""
    check(isinstance(d, dict), f"{where}: expected an object, got {_kind(d)}")
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in fields(cls) if f.init}  # type: ignore[arg-type]
    for k in d:
        check(k in known, f"{where}: unknown field {str(k)[:40]!r}")
    kw: dict[str, Any] = {}
    for name in known:
        check(name in d, f"{where}: missing field '{name}'")
        kw[name] = _value(d[name], hints[name], f"{where}.{name}")
    try:
        return cls(**kw)
    except SpillHlsError as exc:  # a precision string the parser refuses
        raise IRError(f"IR: {where}: {exc}") from None


def _kind(v: Any) -> str:
    return {
        dict: "an object",
        list: "an array",
        str: "a string",
        bool: "a boolean",
        type(None): "null",
        int: "an integer",
        float: "a number",
    }.get(type(v), type(v).__name__)


def _value(v: Any, hint: Any, where: str) -> Any:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is Any:
        return v
    if origin in (typing.Union, types.UnionType):
        if v is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _value(v, inner, where)
    if origin is Literal:
        check(v in args, f"{where}: {str(v)[:40]!r}, expected {' or '.join(map(repr, args))}")
        return v
    if origin is list:
        check(isinstance(v, list), f"{where}: expected an array, got {_kind(v)}")
        (inner,) = args
        if inner is int and all(type(x) is int and -_MAX_INT <= x < _MAX_INT for x in v):
            return list(v)  # the fast path of constants' raw words
        if inner is float and all(type(x) in (int, float) and math.isfinite(x) for x in v):
            return [float(x) for x in v]
        return [_value(x, inner, f"{where}[{i}]") for i, x in enumerate(v)]
    if origin is dict:
        check(isinstance(v, dict) and all(isinstance(k, str) for k in v), f"{where}: expected an object")
        return dict(v)
    if hint is bool:
        check(isinstance(v, bool), f"{where}: expected a boolean, got {_kind(v)}")
        return v
    if hint is int:
        check(
            type(v) is int and -_MAX_INT <= v < _MAX_INT,
            f"{where}: expected a 64-bit integer, got {_kind(v)}",
        )
        return v
    if hint is float:
        ok = type(v) in (int, float) and math.isfinite(v)
        check(ok, f"{where}: expected a finite number, got {_kind(v) if type(v) is not float else v}")
        return float(v)
    if hint is str or hint is Precision:  # a precision is parsed by its part (an IRError naming it)
        check(isinstance(v, str) and len(v) <= 4096, f"{where}: expected a string, got {_kind(v)}")
        return v
    return build(hint, v, where)
