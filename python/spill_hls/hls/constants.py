"""The run-time constants file of an observer design (README.md.j2 "Run-time constants", IR.md):
the block of 32-bit words the host writes into a converted project between spills, so that a new
machine needs no resynthesis.

Layout, little-endian 32-bit words: a 12-word header, then the block.

    0-1  magic "SPILLCST"           5-10  the shape: max latency, lines, hypotheses, compartments,
    2    format version (1)               cycles, substeps (the project's sizes fixed at conversion)
    3-4  the project's hash          11    the block's word count
    block: word 0 the latency (an unsigned integer), then the op's SCALARS and ARRAYS in order,
    each an IEEE float32 bit pattern.

The project's hash is the first 64 bits of the sha256 of its ir.json without what the block
carries (and without the source and warnings): constants written for one design are refused by
another, in one line, here, by `verify` and by the csim testbench alike.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from spill_hls.errors import SpillHlsError
from spill_hls.ir import IR
from spill_hls.ir.ops.observer import Observer
from spill_hls.outputs import atomic_path

MAGIC = b"SPILLCST"
VERSION = 1
HEADER_WORDS = 12
SHAPE_NAMES = ("max latency", "lines", "hypotheses", "compartments", "cycles", "substeps")
#: A constants file larger than this is refused before it is read (a block is ~10^4 words).
MAX_BYTES = 1 << 26


def constants_op(ir: IR) -> Observer | None:
    """The design's observer, whose constants are a run-time block, or None."""
    return next((ly for ly in ir.layers if isinstance(ly, Observer)), None)


def observer_op(ir: IR, where: str = "the project") -> Observer:
    """The design's one observer, whose constants the block carries."""
    ops = [ly for ly in ir.layers if isinstance(ly, Observer)]
    if len(ops) != 1:
        raise SpillHlsError(
            f"{where} has no observer ({ir.kind}): only an observer design has run-time constants"
            if not ops
            else f"{where} has {len(ops)} observers; a constants file holds one"
        )
    return ops[0]


def _reloadable() -> tuple[str, ...]:
    return ("latency", *Observer.SCALARS, *Observer.ARRAYS)


def design_hash(ir: IR) -> str:
    """16 hex digits naming the design: its ir.json without the block's values, source and warnings."""
    d = ir.to_dict()
    d.pop("source", None)
    d.pop("warnings", None)
    for layer, op in zip(d["layers"], ir.layers, strict=True):
        if isinstance(op, Observer):
            for k in _reloadable():
                layer.pop(k, None)
            layer["max_latency"] = op.latency_max
    text = json.dumps(d, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


@dataclass(frozen=True)
class Shape:
    """The sizes a block is laid out for (the header's words 5-10)."""

    max_latency: int
    lines: int
    hypotheses: int
    compartments: int
    cycles: int
    substeps: int

    @classmethod
    def of(cls, op: Observer) -> Shape:
        return cls(op.latency_max, op.lines, op.hypotheses, op.compartments, op.cycles, op.substeps)

    def words(self) -> list[int]:
        return [self.max_latency, self.lines, self.hypotheses, self.compartments, self.cycles, self.substeps]


def block_words(op: Observer) -> np.ndarray:
    """The op's block, (constants_words,) uint32: the latency, then SCALARS and ARRAYS as float32 bits."""
    floats = [getattr(op, k) for k in Observer.SCALARS]
    for k in Observer.ARRAYS:
        floats.extend(getattr(op, k))
    bits = np.asarray(floats, dtype=np.float32).view(np.uint32)
    return np.concatenate([np.asarray([op.latency], dtype=np.uint32), bits])


def header_words(ir: IR, op: Observer) -> np.ndarray:
    h = design_hash(ir)
    magic = np.frombuffer(MAGIC, dtype="<u4")
    return np.concatenate(
        [magic, [VERSION, int(h[:8], 16), int(h[8:], 16)], Shape.of(op).words(), [op.constants_words()]]
    ).astype("<u4")


def constants_bytes(ir: IR, op: Observer) -> bytes:
    """The file for the design `ir` whose observer holds the machine's values `op`."""
    return header_words(ir, op).tobytes() + block_words(op).astype("<u4").tobytes()


def with_values(ir: IR, values: dict[str, Any]) -> IR:
    """A copy of `ir` whose observer carries `values` (the latency, SCALARS, ARRAYS), validated."""
    d = ir.to_dict()
    for layer, op in zip(d["layers"], ir.layers, strict=True):
        if isinstance(op, Observer):
            layer.update({k: values[k] for k in _reloadable()})
    return IR.from_dict(d)


def read_constants(path: str | Path, ir: IR) -> IR:
    """The design `ir` with the constants of the file at `path`; one line naming what is wrong with
    a file of another format version, project or shape, or a truncated one."""
    p = Path(path)
    if not p.is_file():
        raise SpillHlsError(f"{p}: no such constants file")
    if p.stat().st_size > MAX_BYTES:
        raise SpillHlsError(f"{p}: {p.stat().st_size} bytes, more than a constants file holds")
    data = p.read_bytes()
    op = observer_op(ir)
    if len(data) < 4 * HEADER_WORDS or data[:8] != MAGIC:
        raise SpillHlsError(f"{p}: not a spill-hls constants file (no SPILLCST header)")
    head = np.frombuffer(data[: 4 * HEADER_WORDS], dtype="<u4")
    mine = header_words(ir, op)
    if head[2] != VERSION:
        raise SpillHlsError(f"{p}: constants format version {head[2]}, this project reads version {VERSION}")
    for i, name in enumerate(SHAPE_NAMES):
        if head[5 + i] != mine[5 + i]:
            raise SpillHlsError(
                f"{p}: constants of another shape ({name} {head[5 + i]}, this project's {mine[5 + i]})"
            )
    if head[3] != mine[3] or head[4] != mine[4]:
        raise SpillHlsError(
            f"{p}: constants for another project (hash {head[3]:08x}{head[4]:08x}, this project's "
            f"{mine[3]:08x}{mine[4]:08x})"
        )
    n = op.constants_words()
    if head[11] != n or len(data) != 4 * (HEADER_WORDS + n):
        raise SpillHlsError(f"{p}: {len(data)} bytes, a block of {n} words has {4 * (HEADER_WORDS + n)}")
    words = np.frombuffer(data[4 * HEADER_WORDS :], dtype="<u4")
    if not 1 <= int(words[0]) <= op.latency_max:
        raise SpillHlsError(f"{p}: latency {int(words[0])} outside [1, {op.latency_max}]")
    floats = words[1:].view(np.float32).astype(np.float64)
    if not np.all(np.isfinite(floats)):
        raise SpillHlsError(f"{p}: a constant is not a finite float32")
    values: dict[str, Any] = {"latency": int(words[0])}
    at = 0
    for k in Observer.SCALARS:
        values[k] = float(floats[at])
        at += 1
    for k, size in op.array_sizes().items():
        values[k] = [float(x) for x in floats[at : at + size]]
        at += size
    try:
        return with_values(ir, values)
    except SpillHlsError as exc:
        raise SpillHlsError(f"{p}: {exc}") from None


def write_constants(path: str | Path, data: bytes) -> Path:
    """Write a constants file whole (a temporary file renamed into place; `check_output_file` first)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)
