"""gru: PyTorch GRUCell, gate order (r, z, n), reset-after (firmware/ops/gru.h `gru`, IR.md section 4).

W_ih and W_hh have their own reuse factors, as hls4ml gives them (`ReuseFactor`,
`RecurrentReuseFactor`): `reuse_factor` is W_ih's, `recurrent_reuse_factor` W_hh's (None: the same).
The kernel is one pipelined function, so its interval is the larger of the two.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from spill_hls.ir.core import MAX_REUSE, Const, check
from spill_hls.ir.ops.base import Op
from spill_hls.ir.precision import Precision

if TYPE_CHECKING:
    from spill_hls.ir.ir import IR


@dataclass(kw_only=True)
class GRU(Op):
    OP = "gru"
    CLASSES = ("weight", "bias", "accum", "activation", "state", "table")
    TUNABLE = True
    RECURRENT = True
    PRECISIONS = ("accum", "activation", "table")

    name: str
    inputs: list[str]
    output: str  # the hidden-state tensor (role "state")
    n_in: int
    hidden: int
    reuse_factor: int  # W_ih's
    accum: Precision
    activation: Precision  # gate pre-activations = table inputs
    table: Precision  # gate values r, z, n (table outputs)
    w_ih: Const
    w_hh: Const
    b_ih: Const
    b_hh: Const
    sigmoid: str = "sigmoid"
    tanh: str = "tanh"
    recurrent_reuse_factor: int | None = None  # W_hh's; None: reuse_factor
    op: Literal["gru"] = "gru"

    @property
    def reuse_hh(self) -> int:
        return self.reuse_factor if self.recurrent_reuse_factor is None else self.recurrent_reuse_factor

    def reuse_text(self) -> str:
        if self.reuse_hh == self.reuse_factor:
            return str(self.reuse_factor)
        return f"{self.reuse_factor} (W_ih) / {self.reuse_hh} (W_hh)"

    def interval(self) -> int:
        """The kernel's initiation interval: the slower of the two matrix-vector products."""
        return max(self.reuse_factor, self.reuse_hh)

    def multipliers_ih(self) -> int:
        return max(1, math.ceil(self.products_ih() / self.reuse_factor))

    def multipliers_hh(self) -> int:
        return max(1, math.ceil(self.products_hh() / self.reuse_hh))

    def products(self) -> int:
        return self.products_ih() + self.products_hh()

    def products_ih(self) -> int:
        return 3 * self.hidden * self.n_in

    def products_hh(self) -> int:
        return 3 * self.hidden * self.hidden

    def check(self, ir: IR, n_in: int) -> None:
        h = self.hidden
        rr = self.recurrent_reuse_factor
        check(
            rr is None or 1 <= rr <= MAX_REUSE,
            f"{self.name}: recurrent reuse factor {rr} outside [1, {MAX_REUSE}]",
        )
        check(n_in == self.n_in and ir.tensor(self.output).size == h, f"{self.name}: sizes")
        check(ir.tensor(self.output).role == "state", f"{self.name}: hidden state must be a state tensor")
        for k, shape in (
            ("w_ih", [3 * h, self.n_in]),
            ("w_hh", [3 * h, h]),
            ("b_ih", [3 * h]),
            ("b_hh", [3 * h]),
        ):
            getattr(self, k).check(shape, f"{self.name}.{k}")
        tables = {t.name: t for t in ir.tables}
        for tn, fn in ((self.sigmoid, "sigmoid"), (self.tanh, "tanh")):
            check(tn in tables and tables[tn].function == fn, f"{self.name}: no {fn} table {tn!r}")
            check(
                tables[tn].input_precision == self.activation and tables[tn].values.precision == self.table,
                f"{self.name}: table {tn} precisions differ from the layer's",
            )
