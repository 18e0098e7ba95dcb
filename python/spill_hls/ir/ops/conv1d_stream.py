"""conv1d_stream: causal dilated Conv1d, newest output only, from a line buffer of the layer's input
(firmware/ops/conv1d_stream.h `conv1d_stream`, IR.md section 4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from spill_hls.ir.core import ACTIVATIONS, MAX_SIZE, Const, check
from spill_hls.ir.ops.base import Op, Signal, weighted_sum_error
from spill_hls.ir.precision import Precision

if TYPE_CHECKING:
    from spill_hls.ir.ir import IR


def buffer_length(kernel_size: int, dilation: int) -> int:
    """Samples a causal dilated kernel reads: the newest and (k - 1) * d before it."""
    return (kernel_size - 1) * dilation + 1


@dataclass(kw_only=True)
class Conv1DStream(Op):
    OP = "conv1d_stream"
    CLASSES = ("weight", "bias", "accum", "activation")
    TUNABLE = True
    PRECISIONS = ("accum",)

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
    accum: Precision
    weight: Const  # (c_out, c_in, kernel_size)
    bias: Const
    op: Literal["conv1d_stream"] = "conv1d_stream"

    @property
    def n_in(self) -> int:
        """Input values per tick (the channels): what a layer's gathered inputs must add up to."""
        return self.c_in

    @property
    def buffer_length(self) -> int:
        return buffer_length(self.kernel_size, self.dilation)

    def state(self) -> list[str]:
        return [self.buffer]

    def products(self) -> int:
        return self.c_out * self.c_in * self.kernel_size

    def error_bound(self, ir: IR, signal: Signal) -> float:
        return weighted_sum_error(self, ir, self.weight, self.bias, self.accum, signal)

    def check(self, ir: IR, n_in: int) -> None:
        check(self.activation in ACTIVATIONS, f"{self.name}: activation {self.activation!r}")
        check(
            1 <= self.kernel_size <= MAX_SIZE and 1 <= self.dilation <= MAX_SIZE,
            f"{self.name}: kernel/dilation",
        )
        check(n_in == self.c_in and ir.tensor(self.output).size == self.c_out, f"{self.name}: sizes")
        buf = ir.tensor(self.buffer)
        check(
            buf.role == "state" and buf.size == self.c_in * self.buffer_length,
            f"{self.name}: line buffer size",
        )
        check(
            buf.precision == ir.tensor(self.inputs[0]).precision, f"{self.name}: buffer precision != input's"
        )
        self.weight.check([self.c_out, self.c_in, self.kernel_size], f"{self.name}.weight")
        self.bias.check([self.c_out], f"{self.name}.bias")
