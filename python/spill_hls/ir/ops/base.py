"""What every op of the IR has: a name, inputs, an output tensor, a reuse factor and an accumulator.

Each op module (dense, gru, conv1d_stream, pid) adds its fields, the precision classes a config may
set for it (CLASSES), its constants, its product count and its own checks; the rest of the code asks
the op instead of listing its fields.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np

from spill_hls.ir.core import MAX_REUSE, Const, Part, check
from spill_hls.ir.precision import Precision

if TYPE_CHECKING:
    from spill_hls.ir.ir import IR


@dataclass(frozen=True)
class Signal:
    """What an op's worst-case error bound starts from: the error on its input, the magnitudes its
    input and result reach, and for an op with state the ticks run and the state's magnitude."""

    eps_in: float
    x_max: float
    y_max: float = 0.0
    ticks: int = 0
    state_max: float = 0.0


def cast_error(precision: Precision) -> float:
    """The largest error of one cast into `precision` (half an LSB if it rounds, else one)."""
    return precision.lsb / 2 if precision.rounds else precision.lsb


def quantised(c: Const) -> np.ndarray:
    """The values `c` holds, shaped."""
    return np.asarray(c.precision.raw_to_float(c.raw)).reshape(c.shape)


def const_error(c: Const) -> np.ndarray:
    """|quantised - source| of each value of `c`, shaped."""
    return np.abs(np.asarray(c.precision.raw_to_float(c.raw)) - np.asarray(c.source)).reshape(c.shape)


def weighted_sum_error(
    ly: Op, ir: IR, weight: Const, bias: Const | None, accum: Precision, signal: Signal
) -> float:
    """Worst-case error of y = act(accum(bias + sum w x)) (a dense layer, a convolution's newest
    output) given its input's error and the input and result magnitudes; inf where it may saturate."""
    w = quantised(weight).reshape(weight.shape[0], -1)
    dw = const_error(weight).reshape(weight.shape[0], -1)
    db = const_error(bias) if bias is not None else np.zeros(w.shape[0])
    err = np.abs(w).sum(1) * signal.eps_in + dw.sum(1) * (signal.x_max + signal.eps_in) + db
    x = ir.tensor(ly.inputs[0]).precision
    need = weight.precision.frac + x.frac
    if bias is not None:
        need = max(need, bias.precision.frac)
    err += (w.shape[1] + 1) * cast_error(accum) * (0.0 if accum.frac >= need else 1.0)
    out = ir.tensor(ly.output).precision
    if signal.y_max + float(err.max()) > out.max_value:
        return float("inf")  # the result can saturate: no bound
    return float(err.max()) + cast_error(out)


class Op(Part):
    """The base of the op dataclasses; each declares every field itself, in its ir.json order."""

    OP: ClassVar[str]
    #: The precision classes a `LayerName:` entry may set for a layer of this op.
    CLASSES: ClassVar[tuple[str, ...]]
    #: Whether `--reuse-factor auto` tunes it: its reuse factor shares fixed-point multipliers.
    TUNABLE: ClassVar[bool] = False
    #: Whether it has a recurrent matrix with its own reuse factor (hls4ml's RecurrentReuseFactor).
    RECURRENT: ClassVar[bool] = False

    op: str  #: the op's name in ir.json, equal to OP
    name: str
    inputs: list[str]
    output: str
    reuse_factor: int
    accum: Precision

    def constants(self) -> list[Const]:
        """The op's constant arrays, weights first."""
        # every op is a dataclass (Op itself is not: each op declares its fields in ir.json's order)
        return [c for f in fields(cast(Any, self)) if isinstance(c := getattr(self, f.name), Const)]

    def state(self) -> list[str]:
        """The state tensors the op owns besides its output."""
        return []

    def products(self) -> int:
        """Multiplications of one tick (what the reuse factor shares out)."""
        raise NotImplementedError

    def multipliers(self, products: int | None = None) -> int:
        """Physical multipliers for `products` (default: all of the op's) at its reuse factor."""
        return max(1, math.ceil((self.products() if products is None else products) / self.reuse_factor))

    def reuse_text(self) -> str:
        """The reuse factor(s) as the project's README states them."""
        return str(self.reuse_factor)

    def datapath_text(self) -> str:
        """How the op computes, for `convert`'s summary: its accumulator."""
        return f"accum {self.accum}"

    def constant_count(self) -> int:
        """Numbers the op holds as constants (weights, biases, gains, ...)."""
        return sum(c.size for c in self.constants())

    def check(self, ir: IR, n_in: int) -> None:
        """The op's own rules, after the common ones (names resolve, one input precision)."""
        raise NotImplementedError

    def error_bound(self, ir: IR, signal: Signal) -> float:
        """Worst-case error of the op's result against the float model's, given `signal`; inf where
        the op has none (a recurrence, float arithmetic): the testbench then uses a sanity bound."""
        return float("inf")

    def check_common(self, ir: IR) -> None:
        check(
            1 <= self.reuse_factor <= MAX_REUSE,
            f"{self.name}: reuse factor {self.reuse_factor} outside [1, {MAX_REUSE}]",
        )
        check(bool(self.inputs), f"{self.name}: no inputs")
        for t in (self.output, *self.state()):
            check(ir.has_tensor(t), f"{self.name}: {t!r} is not a tensor")
