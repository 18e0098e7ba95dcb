"""The IR: a typed, validated, JSON-serialisable description of one controller in fixed point.

The renderer, the estimator and the C++ emulator all read it, so its semantics are exact
(docs in IR.md next to this file): every named tensor has one precision; every layer op
evaluates its expressions in full precision (as ap_fixed does) and rounds only where it
assigns to a typed tensor or accumulator. Constants carry their raw integers, so a reader never
re-quantises.
"""

from __future__ import annotations

import copy
import json
import re
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, Literal

from spill_hls.errors import SpillHlsError
from spill_hls.ir.precision import MAX_LITERAL_WIDTH, Precision

IR_FORMAT = "spill-hls-ir"
IR_VERSION = 1
TICK_US = 100.0
ROLES = ("input", "activation", "state", "output")
ACTIVATIONS = ("linear", "relu")
INDEXING = ("round", "centre", "left")


@dataclass
class Const:
    """A constant array (row-major): the model's float values and their raw integers at `precision`."""

    shape: list[int]
    precision: str
    source: list[float]
    raw: list[int]

    @property
    def size(self) -> int:
        n = 1
        for s in self.shape:
            n *= s
        return n


@dataclass
class Tensor:
    """A named variable of the datapath: the error input, a layer result, or persistent state."""

    name: str
    size: int
    precision: str
    role: str


@dataclass
class Dense:
    """y[o] = cast(act(acc)), acc = accum(bias[o]) then acc = accum(acc + w[o,j] * x[j]) for j in order."""

    name: str
    inputs: list[str]
    output: str
    n_in: int
    n_out: int
    activation: str
    reuse_factor: int
    accum: str
    weight: Const
    bias: Const | None
    op: Literal["dense"] = "dense"


@dataclass
class GRU:
    """PyTorch GRUCell, gate order (r, z, n), reset-after; see IR.md for the exact cast sequence."""

    name: str
    inputs: list[str]
    output: str  # the hidden-state tensor (role "state")
    n_in: int
    hidden: int
    reuse_factor: int
    accum: str
    activation: str  # gate pre-activations = table inputs
    table: str  # gate values r, z, n (table outputs)
    w_ih: Const
    w_hh: Const
    b_ih: Const
    b_hh: Const
    sigmoid: str = "sigmoid"
    tanh: str = "tanh"
    op: Literal["gru"] = "gru"


@dataclass
class Conv1DStream:
    """Causal dilated Conv1d, newest output only, from a line buffer of the layer's input."""

    name: str
    inputs: list[str]
    output: str
    buffer: str  # state tensor: c_in x buffer_length, oldest first, same precision as the input
    c_in: int
    c_out: int
    kernel_size: int
    dilation: int
    activation: str
    reuse_factor: int
    accum: str
    weight: Const  # (c_out, c_in, kernel_size)
    bias: Const
    op: Literal["conv1d_stream"] = "conv1d_stream"

    @property
    def buffer_length(self) -> int:
        return (self.kernel_size - 1) * self.dilation + 1


@dataclass
class PID:
    """PID on the error with a clamped integrator and anti-windup against the output bound."""

    name: str
    inputs: list[str]
    output: str
    integral: str  # state tensor (1)
    prev_error: str  # state tensor (1), precision of the input
    accum: str
    gains: Const  # (gp, gi, gd), weight precision
    integral_limit: Const  # (1,), the integrator's precision
    reuse_factor: int = 1
    op: Literal["pid"] = "pid"


Layer = Dense | GRU | Conv1DStream | PID
_LAYER_TYPES: dict[str, type] = {"dense": Dense, "gru": GRU, "conv1d_stream": Conv1DStream, "pid": PID}


@dataclass
class Table:
    """f(x) sampled at `size` points over [-range, range); index = raw(index_precision(x + range))."""

    name: str
    function: str  # "sigmoid" | "tanh"
    size: int  # a power of two
    range: float  # a power of two >= 1
    indexing: str  # "round" (grid points, rounded index) | "centre" | "left"
    input_precision: str
    index_precision: str  # ap_ufixed<log2(size), log2(range)+1, AP_RND|AP_TRN, AP_SAT>
    values: Const


@dataclass
class Output:
    """action = out(clamp(source, -bound, bound)); bound = min(clip, 80 A) truncated into `precision`."""

    source: str
    precision: str
    bound: float
    bound_raw: int
    feedback: str | None = None  # state tensor that receives the action (GRU's previous action)


@dataclass
class Target:
    part: str
    clock_period_ns: float
    top: str = "spill_controller"
    tick_us: float = TICK_US


@dataclass
class IR:
    name: str
    kind: str
    input_precision: str  # s arrives in it; e = input(s - 1)
    tensors: list[Tensor]
    layers: list[Layer]
    tables: list[Table]
    output: Output
    target: Target
    source: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    format: str = IR_FORMAT
    version: int = IR_VERSION

    # ----- access
    def tensor(self, name: str) -> Tensor:
        for t in self.tensors:
            if t.name == name:
                return t
        raise KeyError(name)

    def table(self, name: str) -> Table:
        for t in self.tables:
            if t.name == name:
                return t
        raise KeyError(name)

    # ----- serialisation
    def to_dict(self) -> dict[str, Any]:
        d = _plain(self)
        return {"format": d.pop("format"), "version": d.pop("version"), **d}

    def to_json(self) -> str:
        """Indented JSON, each array of numbers on one line (a 64-unit GRU: 0.05 s, not 0.5 s)."""
        blobs: list[str] = []

        def pack(o: Any) -> Any:
            if isinstance(o, dict):
                return {k: pack(v) for k, v in o.items()}
            if isinstance(o, list):
                if len(o) > 1 and _numbers(o):
                    blobs.append(json.dumps(o))
                    return f"\x00{len(blobs) - 1}\x00"
                return [pack(x) for x in o]
            return o

        text = json.dumps(pack(self.to_dict()), indent=1)
        return re.sub(r'"\\u0000(\d+)\\u0000"', lambda m: blobs[int(m.group(1))], text)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> IR:
        if not isinstance(d, dict) or d.get("format") != IR_FORMAT:
            raise SpillHlsError(f"not a spill-hls IR (no '{IR_FORMAT}' header)")
        if d.get("version") != IR_VERSION:
            raise SpillHlsError(f"IR version {d.get('version')!r}, this spill-hls reads {IR_VERSION}")
        try:
            layers: list[Layer] = []
            for ld in d["layers"]:
                ld = dict(ld)
                op = ld.get("op")
                if op not in _LAYER_TYPES:
                    raise SpillHlsError(f"IR: unknown layer op {op!r}")
                for k in ("weight", "bias", "w_ih", "w_hh", "b_ih", "b_hh", "gains", "integral_limit"):
                    if isinstance(ld.get(k), dict):
                        ld[k] = Const(**ld[k])
                layers.append(_LAYER_TYPES[op](**ld))
            tables = [Table(**{**t, "values": Const(**t["values"])}) for t in d["tables"]]
            ir = cls(
                name=d["name"],
                kind=d["kind"],
                input_precision=d["input_precision"],
                tensors=[Tensor(**t) for t in d["tensors"]],
                layers=layers,
                tables=tables,
                output=Output(**d["output"]),
                target=Target(**d["target"]),
                source=dict(d.get("source", {})),
                warnings=list(d.get("warnings", [])),
            )
        except (KeyError, TypeError) as exc:
            raise SpillHlsError(f"IR is malformed: {type(exc).__name__}: {exc}") from None
        validate(ir)
        return ir


def _numbers(o: list[Any]) -> bool:
    return all(type(x) is int or type(x) is float for x in o)


def _plain(o: Any) -> Any:
    """dataclasses.asdict without its per-element deep copy (arrays of numbers are copied whole)."""
    if is_dataclass(o) and not isinstance(o, type):
        return {f.name: _plain(getattr(o, f.name)) for f in fields(o)}
    if isinstance(o, list):
        return list(o) if _numbers(o) else [_plain(x) for x in o]
    if isinstance(o, dict):
        return {k: _plain(v) for k, v in o.items()}
    return copy.deepcopy(o)


def load_ir(path: str | Path) -> IR:
    """Read and validate an ir.json (a project folder's or a file)."""
    p = Path(path)
    if p.is_dir():
        p = p / "ir.json"
    try:
        d = json.loads(p.read_text())
    except FileNotFoundError:
        raise SpillHlsError(f"{p}: no such IR file") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise SpillHlsError(f"{p}: not a readable IR ({type(exc).__name__})") from None
    return IR.from_dict(d)


# ----- validation
def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise SpillHlsError(f"IR: {msg}")


def _check_const(c: Const | None, shape: list[int], where: str) -> None:
    _check(c is not None, f"{where}: missing")
    assert c is not None
    _check(list(c.shape) == list(shape), f"{where}: shape {c.shape}, expected {shape}")
    _check(
        len(c.raw) == c.size and len(c.source) == c.size, f"{where}: {len(c.raw)} values for shape {c.shape}"
    )
    f = Precision.parse(c.precision)
    _check(f.width <= MAX_LITERAL_WIDTH, f"{where}: {c.precision} is wider than {MAX_LITERAL_WIDTH} bits")
    _check(
        all(isinstance(r, int) and f.raw_min <= r <= f.raw_max for r in c.raw),
        f"{where}: raw value outside {c.precision}",
    )


def validate(ir: IR) -> None:
    """Refuse an IR that the renderer or an interpreter could not execute as documented."""
    _check(ir.kind in ("gru", "tcn", "pid"), f"unknown kind {ir.kind!r}")
    Precision.parse(ir.input_precision)
    names = [t.name for t in ir.tensors]
    _check(len(set(names)) == len(names), "duplicate tensor names")
    for t in ir.tensors:
        _check(t.role in ROLES, f"tensor {t.name}: role {t.role!r}")
        _check(t.size >= 1, f"tensor {t.name}: size {t.size}")
        _check(Precision.parse(t.precision).width <= 64, f"tensor {t.name}: wider than 64 bits")
    _check("e" in names and ir.tensor("e").precision == ir.input_precision, "tensor 'e' must hold the input")
    tables = {t.name: t for t in ir.tables}
    for tb in ir.tables:
        _check(tb.function in ("sigmoid", "tanh"), f"table {tb.name}: function {tb.function!r}")
        _check(
            tb.size >= 2 and tb.size & (tb.size - 1) == 0,
            f"table {tb.name}: size {tb.size} not a power of two",
        )
        r = int(tb.range)
        _check(
            tb.range == r and r >= 1 and r & (r - 1) == 0,
            f"table {tb.name}: range {tb.range} not a power of two >= 1",
        )
        _check(tb.size >= 2 * r, f"table {tb.name}: size {tb.size} below 2 * range")
        _check(tb.indexing in INDEXING, f"table {tb.name}: indexing {tb.indexing!r}")
        _check_const(tb.values, [tb.size], f"table {tb.name}")
        Precision.parse(tb.index_precision)
    produced = {t.name for t in ir.tensors if t.role in ("input", "state")}
    layer_names: set[str] = set()
    for ly in ir.layers:
        _check(ly.name not in layer_names, f"duplicate layer {ly.name}")
        layer_names.add(ly.name)
        _check(ly.reuse_factor >= 1, f"{ly.name}: reuse factor {ly.reuse_factor}")
        Precision.parse(ly.accum)
        for i in ly.inputs:
            _check(i in produced, f"{ly.name}: input {i!r} not computed before it")
        _check(ly.output in names, f"{ly.name}: output {ly.output!r} is not a tensor")
        n_in = sum(ir.tensor(i).size for i in ly.inputs)
        precisions = {ir.tensor(i).precision for i in ly.inputs}
        _check(
            len(precisions) == 1,
            f"{ly.name}: its inputs differ in precision ({', '.join(sorted(precisions))})",
        )
        if isinstance(ly, Dense):
            _check(ly.activation in ACTIVATIONS, f"{ly.name}: activation {ly.activation!r}")
            _check(n_in == ly.n_in and ir.tensor(ly.output).size == ly.n_out, f"{ly.name}: sizes")
            _check_const(ly.weight, [ly.n_out, ly.n_in], f"{ly.name}.weight")
            if ly.bias is not None:
                _check_const(ly.bias, [ly.n_out], f"{ly.name}.bias")
        elif isinstance(ly, GRU):
            h = ly.hidden
            _check(n_in == ly.n_in and ir.tensor(ly.output).size == h, f"{ly.name}: sizes")
            _check(ir.tensor(ly.output).role == "state", f"{ly.name}: hidden state must be a state tensor")
            for k, shape in (
                ("w_ih", [3 * h, ly.n_in]),
                ("w_hh", [3 * h, h]),
                ("b_ih", [3 * h]),
                ("b_hh", [3 * h]),
            ):
                _check_const(getattr(ly, k), shape, f"{ly.name}.{k}")
            for tn, fn in ((ly.sigmoid, "sigmoid"), (ly.tanh, "tanh")):
                _check(tn in tables and tables[tn].function == fn, f"{ly.name}: no {fn} table {tn!r}")
                _check(
                    tables[tn].input_precision == ly.activation and tables[tn].values.precision == ly.table,
                    f"{ly.name}: table {tn} precisions differ from the layer's",
                )
        elif isinstance(ly, Conv1DStream):
            _check(ly.activation in ACTIVATIONS, f"{ly.name}: activation {ly.activation!r}")
            _check(ly.kernel_size >= 1 and ly.dilation >= 1, f"{ly.name}: kernel/dilation")
            _check(n_in == ly.c_in and ir.tensor(ly.output).size == ly.c_out, f"{ly.name}: sizes")
            buf = ir.tensor(ly.buffer)
            _check(
                buf.role == "state" and buf.size == ly.c_in * ly.buffer_length, f"{ly.name}: line buffer size"
            )
            _check(
                buf.precision == ir.tensor(ly.inputs[0]).precision, f"{ly.name}: buffer precision != input's"
            )
            _check_const(ly.weight, [ly.c_out, ly.c_in, ly.kernel_size], f"{ly.name}.weight")
            _check_const(ly.bias, [ly.c_out], f"{ly.name}.bias")
        elif isinstance(ly, PID):
            _check(n_in == 1 and ir.tensor(ly.output).size == 1, f"{ly.name}: sizes")
            _check_const(ly.gains, [3], f"{ly.name}.gains")
            _check_const(ly.integral_limit, [1], f"{ly.name}.integral_limit")
            _check(
                ir.tensor(ly.integral).precision == ly.integral_limit.precision,
                f"{ly.name}: integrator precision",
            )
            _check(
                ir.tensor(ly.prev_error).precision == ir.input_precision, f"{ly.name}: prev_error precision"
            )
        produced.add(ly.output)
    out = ir.output
    _check(out.source in produced, f"output source {out.source!r} is not computed")
    of = Precision.parse(out.precision)
    _check(of.signed and of.width <= MAX_LITERAL_WIDTH, f"output {out.precision}: must be signed, <= 53 bits")
    _check(
        0 <= out.bound_raw <= of.raw_max and -out.bound_raw >= of.raw_min, "output bound outside its format"
    )
    if out.feedback is not None:
        fb = ir.tensor(out.feedback)
        _check(
            fb.role == "state" and fb.precision == out.precision and fb.size == 1, "output feedback tensor"
        )
    _check(ir.target.clock_period_ns > 0, "clock period must be > 0")
