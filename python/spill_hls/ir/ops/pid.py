"""pid: PID on the error with a clamped integrator and anti-windup against the output bound
(firmware/ops/pid.h `pid`, IR.md section 4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from spill_hls.ir.core import Const, check
from spill_hls.ir.ops.base import Op, Signal, cast_error, const_error, quantised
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

    def error_bound(self, ir: IR, signal: Signal) -> float:
        """Worst case over `signal.ticks` ticks of errors |e| <= x_max, |integral| <= state_max, valid
        while the float PID neither saturates nor clamps its integrator (the caller checks that)."""
        gq, dg = quantised(self.gains), const_error(self.gains)
        eps_e = signal.eps_in
        state = ir.tensor(self.integral).precision
        eps_int = signal.ticks * (eps_e + cast_error(state))
        mags = np.array([signal.x_max, signal.state_max, 2 * signal.x_max])
        errs = np.array([eps_e, eps_int, 2 * eps_e])
        err = float(np.sum(np.abs(gq) * errs + dg * (mags + errs)))
        err += (
            3 * cast_error(self.accum)
            if self.accum.frac < self.gains.precision.frac + max(ir.input_precision.frac, state.frac)
            else 0.0
        )
        return err + cast_error(ir.tensor(self.output).precision)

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
