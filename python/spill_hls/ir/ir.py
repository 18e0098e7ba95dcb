"""The IR: a typed, validated, JSON-serialisable description of one controller in fixed point.

The renderer, the estimator and the C++ emulator all read it, so its semantics are exact
(docs in IR.md): every named tensor has one precision; every layer op evaluates its expressions
in full precision (as ap_fixed does) and rounds only where it assigns to a typed tensor or
accumulator. Constants carry their raw integers, so a reader never re-quantises. An ir.json is
untrusted input: `IR.from_dict` checks every field's type and `validate` every range and relation
before anything reaches C++, and both fail with one `IR: ...` line.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import re
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

from spill_hls.errors import SpillHlsError
from spill_hls.ir.core import (
    BACKENDS,
    CLOCK_MAX_NS,
    CLOCK_MIN_NS,
    MAX_SIZE,
    ROLES,
    TICK_US,
    IRError,
    Output,
    Part,
    Table,
    Target,
    Tensor,
    build,
    check,
)
from spill_hls.ir.ops import OPS, Layer
from spill_hls.ir.precision import MAX_LITERAL_WIDTH, Precision, common_family
from spill_hls.ir.program import emulator

IR_FORMAT = "spill-hls-ir"
IR_VERSION = 1
KINDS = ("gru", "tcn", "pid", "observer", "observer-gru", "graph")


@dataclass(kw_only=True)
class IR(Part):
    PRECISIONS = ("input_precision",)
    name: str
    kind: str
    input_precision: Precision  # s arrives in it; e = input(s - 1)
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
    def has_tensor(self, name: str) -> bool:
        return any(t.name == name for t in self.tensors)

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
    def from_dict(cls, d: Any) -> IR:
        """Build and validate an IR from its JSON mapping; one `IR: ...` SpillHlsError if it is bad."""
        if not isinstance(d, dict) or d.get("format") != IR_FORMAT:
            raise IRError(f"IR: not a spill-hls IR (no '{IR_FORMAT}' header)")
        if d.get("version") != IR_VERSION:
            raise IRError(f"IR: version {str(d.get('version'))[:20]}, this spill-hls reads {IR_VERSION}")
        layers = d.get("layers")
        if not isinstance(layers, list):
            raise IRError("IR: layers: expected an array")
        ops = []
        for i, ld in enumerate(layers):
            check(isinstance(ld, dict), f"layers[{i}]: expected an object")
            op = ld.get("op")
            check(
                isinstance(op, str) and op in OPS,
                f"layers[{i}]: unknown op {str(op)[:40]!r} (known: {', '.join(OPS)})",
            )
            ops.append(build(OPS[op], ld, f"layers[{i}]"))
        ir = build(cls, {**d, "layers": []}, "ir")
        ir.layers = ops
        validate(ir)
        return ir


def _numbers(o: list[Any]) -> bool:
    return all(type(x) is int or type(x) is float for x in o)


def _plain(o: Any) -> Any:
    """dataclasses.asdict without its per-element deep copy (arrays of numbers are copied whole);
    a Precision becomes its canonical spelling."""
    if isinstance(o, Precision):
        return str(o)
    if is_dataclass(o) and not isinstance(o, type):
        return {f.name: _plain(getattr(o, f.name)) for f in fields(o)}
    if isinstance(o, list):
        return list(o) if _numbers(o) else [_plain(x) for x in o]
    if isinstance(o, dict):
        return {k: _plain(v) for k, v in o.items()}
    return copy.deepcopy(o)


def all_precisions(o: Any) -> list[Precision]:
    """Every Precision an IR (or any of its parts) holds."""
    if isinstance(o, Precision):
        return [o]
    if is_dataclass(o) and not isinstance(o, type):
        return [p for f in fields(o) for p in all_precisions(getattr(o, f.name))]
    if isinstance(o, list) and not _numbers(o):
        return [p for x in o for p in all_precisions(x)]
    return []


def _in_family(o: Any, family: str) -> Any:
    """A copy of `o` with every Precision in `family` (nothing shared with `o`: _plain's rule)."""
    if isinstance(o, Precision):
        return o.in_family(family)
    if is_dataclass(o) and not isinstance(o, type):
        changed = {f.name: _in_family(getattr(o, f.name), family) for f in fields(o) if f.init}
        return dataclasses.replace(o, **changed)
    if isinstance(o, list):
        return list(o) if _numbers(o) else [_in_family(x, family) for x in o]
    return copy.deepcopy(o)


def for_backend(ir: IR, backend: str) -> IR:
    """A copy of `ir` for `backend`: every precision spelled in its family (the same words;
    convert/IR.md, section 1) and the target's backend set. One-line refusal for a mode the family
    lacks; the caller validates the result."""
    if backend not in BACKENDS:
        raise SpillHlsError(f"unknown backend {backend!r} (known: {', '.join(BACKENDS)})")
    out = _in_family(ir, BACKENDS[backend])
    out.target = dataclasses.replace(out.target, backend=backend)
    return out


def _no_constant(name: str) -> None:
    raise IRError(f"IR: {name} is not a number JSON allows")


def load_ir(path: str | Path) -> IR:
    """Read and validate an ir.json (a project folder's or a file)."""
    p = Path(path)
    if p.is_dir():
        p = p / "ir.json"
    try:
        d = json.loads(p.read_bytes().decode("utf-8"), parse_constant=_no_constant)
    except FileNotFoundError:
        raise SpillHlsError(f"{p}: no such IR file") from None
    except (OSError, ValueError, RecursionError) as exc:  # JSONDecodeError, UnicodeDecodeError, int digits
        raise SpillHlsError(f"{p}: not a readable IR ({type(exc).__name__})") from None
    return IR.from_dict(d)


# ----- validation
def validate(ir: IR) -> None:
    """Refuse an IR that the renderer or an interpreter could not execute as documented."""
    check(ir.kind in KINDS, f"unknown kind {ir.kind[:40]!r}")
    backend = ir.target.backend
    check(backend in BACKENDS, f"target backend {backend[:40]!r} (known: {', '.join(BACKENDS)})")
    try:
        family = common_family(all_precisions(ir), "the IR")
    except SpillHlsError as exc:
        raise IRError(f"IR: {exc}") from None
    check(
        family == BACKENDS[backend],
        f"backend {backend} takes {BACKENDS[backend]}_fixed precisions, the IR's are {family}_fixed",
    )
    names = [t.name for t in ir.tensors]
    check(len(set(names)) == len(names), "duplicate tensor names")
    for t in ir.tensors:
        check(t.role in ROLES, f"tensor {t.name}: role {t.role[:40]!r}")
        check(1 <= t.size <= MAX_SIZE, f"tensor {t.name}: size {t.size} outside [1, {MAX_SIZE}]")
    check("e" in names and ir.tensor("e").precision == ir.input_precision, "tensor 'e' must hold the input")
    check(len({t.name for t in ir.tables}) == len(ir.tables), "duplicate table names")
    for tb in ir.tables:
        tb.check()
    produced = {t.name for t in ir.tensors if t.role in ("input", "state")}
    layer_names: set[str] = set()
    for ly in ir.layers:
        check(ly.name not in layer_names, f"duplicate layer {ly.name}")
        layer_names.add(ly.name)
        ly.check_common(ir)
        for i in ly.inputs:
            check(i in produced, f"{ly.name}: input {i!r} not computed before it")
        n_in = sum(ir.tensor(i).size for i in ly.inputs)
        precisions = {ir.tensor(i).precision for i in ly.inputs}
        check(
            len(precisions) == 1,
            f"{ly.name}: its inputs differ in precision ({', '.join(sorted(map(str, precisions)))})",
        )
        ly.check(ir, n_in)
        produced.add(ly.output)
    out = ir.output
    check(out.source in produced, f"output source {out.source!r} is not computed")
    of = out.precision
    check(
        of.signed and of.width <= MAX_LITERAL_WIDTH,
        f"output {out.precision}: must be signed, <= {MAX_LITERAL_WIDTH} bits",
    )
    check(
        0 <= out.bound_raw <= of.raw_max and -out.bound_raw >= of.raw_min, "output bound outside its format"
    )
    if out.feedback is not None:
        check(ir.has_tensor(out.feedback), f"output feedback {out.feedback!r} is not a tensor")
        fb = ir.tensor(out.feedback)
        check(fb.role == "state" and fb.precision == out.precision and fb.size == 1, "output feedback tensor")
    tick = ir.target.tick_us
    check(tick == TICK_US, f"target tick_us {tick:g}: the loop's tick is {TICK_US:g} us")
    clock = ir.target.clock_period_ns
    check(
        CLOCK_MIN_NS <= clock < CLOCK_MAX_NS,
        f"clock period {clock:g} ns outside [{CLOCK_MIN_NS:g}, {CLOCK_MAX_NS:g})",
    )
    emulator(ir.to_dict(), 1)  # what only the emulator knows (its 126-bit intermediates), by its own rule
