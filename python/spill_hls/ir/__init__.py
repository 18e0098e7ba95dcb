"""The IR: the contract between the converter's frontend, the HLS backend, the estimator and the
emulator (spec: IR.md beside the converter). It imports no torch, no Jinja and none of its
consumers (the emulator is spill_hls.emulator).

- precision.py: the one typed Precision (canonical spelling, compared by value, bounded);
- core.py: constants, tensors, tables, output, target, and the typed loader of ir.json;
- ops/: one module per op (fields, checks, precision classes, product counts);
- tables.py: the sigmoid and tanh tables, computed once;
- ir.py: the IR container, its JSON form, `load_ir` and `validate`.
"""

from spill_hls.ir.core import (
    INDEXING,
    TICK_US,
    Const,
    IRError,
    Output,
    Table,
    Target,
    Tensor,
    index_precision,
)
from spill_hls.ir.ir import IR, IR_FORMAT, IR_VERSION, load_ir, validate
from spill_hls.ir.ops import OPS, Layer, Op
from spill_hls.ir.precision import Precision, canonical

__all__ = [
    "INDEXING",
    "IR",
    "IR_FORMAT",
    "IR_VERSION",
    "OPS",
    "TICK_US",
    "Const",
    "IRError",
    "Layer",
    "Op",
    "Output",
    "Precision",
    "Table",
    "Target",
    "Tensor",
    "canonical",
    "index_precision",
    "load_ir",
    "validate",
]
