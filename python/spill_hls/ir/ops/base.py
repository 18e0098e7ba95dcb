"""What every op of the IR has: a name, inputs, an output tensor, a reuse factor and an accumulator.

Each op module (dense, gru, conv1d_stream, pid) adds its fields, the precision classes a config may
set for it (CLASSES), its constants, its product count and its own checks; the rest of the code asks
the op instead of listing its fields.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import TYPE_CHECKING, Any, ClassVar, cast

from spill_hls.ir.core import MAX_REUSE, Const, Part, check
from spill_hls.ir.precision import Precision

if TYPE_CHECKING:
    from spill_hls.ir.ir import IR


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

    def check_common(self, ir: IR) -> None:
        check(
            1 <= self.reuse_factor <= MAX_REUSE,
            f"{self.name}: reuse factor {self.reuse_factor} outside [1, {MAX_REUSE}]",
        )
        check(bool(self.inputs), f"{self.name}: no inputs")
        for t in (self.output, *self.state()):
            check(ir.has_tensor(t), f"{self.name}: {t!r} is not a tensor")
