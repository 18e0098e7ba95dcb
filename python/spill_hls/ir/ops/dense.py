"""dense: y[o] = cast(act(acc)), acc = accum(bias[o]) then acc = accum(acc + w[o,j] * x[j]) for j in
order (firmware/ops/dense.h `dense`, IR.md section 4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from spill_hls.ir.core import ACTIVATIONS, Const, check
from spill_hls.ir.ops.base import Op, Signal, weighted_sum_error
from spill_hls.ir.precision import Precision

if TYPE_CHECKING:
    from spill_hls.ir.ir import IR


@dataclass(kw_only=True)
class Dense(Op):
    OP = "dense"
    CLASSES = ("weight", "bias", "accum", "activation")
    TUNABLE = True
    PRECISIONS = ("accum",)

    name: str
    inputs: list[str]
    output: str
    n_in: int
    n_out: int
    activation: str
    reuse_factor: int
    accum: Precision
    weight: Const
    bias: Const | None
    op: Literal["dense"] = "dense"

    def products(self) -> int:
        return self.n_in * self.n_out

    def error_bound(self, ir: IR, signal: Signal) -> float:
        return weighted_sum_error(self, ir, self.weight, self.bias, self.accum, signal)

    def check(self, ir: IR, n_in: int) -> None:
        check(self.activation in ACTIVATIONS, f"{self.name}: activation {self.activation!r}")
        check(n_in == self.n_in and ir.tensor(self.output).size == self.n_out, f"{self.name}: sizes")
        self.weight.check([self.n_out, self.n_in], f"{self.name}.weight")
        if self.bias is not None:
            self.bias.check([self.n_out], f"{self.name}.bias")
