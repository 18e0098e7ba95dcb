"""pid: PID on the error with a clamped integrator and anti-windup against the output bound
(firmware/ops/pid.h `pid`, IR.md section 4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from spill_hls.ir.core import Const, check
from spill_hls.ir.ops.base import Op
from spill_hls.ir.precision import Precision

if TYPE_CHECKING:
    from spill_hls.ir.ir import IR


@dataclass(kw_only=True)
class PID(Op):
    OP = "pid"
    CLASSES = ("weight", "accum", "state")
    TUNABLE = True
    PRECISIONS = ("accum",)

    name: str
    inputs: list[str]
    output: str
    integral: str  # state tensor (1)
    prev_error: str  # state tensor (1), precision of the input
    accum: Precision
    gains: Const  # (gp, gi, gd), weight precision
    integral_limit: Const  # (1,), the integrator's precision
    reuse_factor: int  # the kernel's pipeline interval
    op: Literal["pid"] = "pid"

    def state(self) -> list[str]:
        return [self.integral, self.prev_error]

    def products(self) -> int:
        return 3

    def check(self, ir: IR, n_in: int) -> None:
        check(n_in == 1 and ir.tensor(self.output).size == 1, f"{self.name}: sizes")
        self.gains.check([3], f"{self.name}.gains")
        self.integral_limit.check([1], f"{self.name}.integral_limit")
        check(
            ir.tensor(self.integral).precision == self.integral_limit.precision,
            f"{self.name}: integrator precision",
        )
        check(
            ir.tensor(self.prev_error).precision == ir.input_precision, f"{self.name}: prev_error precision"
        )
