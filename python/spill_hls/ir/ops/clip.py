"""clip: y[i] = Y(lo if x[i] < lo else (hi if x[i] > hi else x[i])), with exact compares, for an
element-wise clamp a controller applies inside its datapath (firmware/ops/clip.h `clip`, IR.md section 4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from spill_hls.ir.core import Const, check
from spill_hls.ir.ops.base import Op
from spill_hls.ir.precision import Precision

if TYPE_CHECKING:
    from spill_hls.ir.ir import IR


@dataclass(kw_only=True)
class Clip(Op):
    OP = "clip"
    #: `activation`: the result's precision (default: the input's); the bounds share it
    CLASSES = ("activation",)
    PRECISIONS = ("accum",)

    name: str
    inputs: list[str]
    output: str
    n_in: int
    reuse_factor: int  # the kernel's pipeline interval
    accum: Precision  # no accumulator: the result's precision (the common field every op has)
    bounds: Const  # (lo, hi), in the result's precision, lo <= hi
    op: Literal["clip"] = "clip"

    def products(self) -> int:
        return 0

    def multipliers(self, products: int | None = None) -> int:
        return 0  # compares and a mux only

    def check(self, ir: IR, n_in: int) -> None:
        check(n_in == self.n_in and ir.tensor(self.output).size == self.n_in, f"{self.name}: sizes")
        self.bounds.check([2], f"{self.name}.bounds")
        check(
            self.bounds.precision == ir.tensor(self.output).precision,
            f"{self.name}: bounds precision {self.bounds.precision} is not the result's",
        )
        check(self.bounds.raw[0] <= self.bounds.raw[1], f"{self.name}: bounds lo > hi")
