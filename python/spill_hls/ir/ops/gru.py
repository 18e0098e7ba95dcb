"""gru: PyTorch GRUCell, gate order (r, z, n), reset-after (kernels.h `gru`, IR.md section 4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from spill_hls.ir.core import Const, check
from spill_hls.ir.ops.base import Op

if TYPE_CHECKING:
    from spill_hls.ir.ir import IR


@dataclass(kw_only=True)
class GRU(Op):
    OP = "gru"
    CLASSES = ("weight", "bias", "accum", "activation", "state", "table")
    PRECISIONS = ("accum", "activation", "table")

    name: str
    inputs: list[str]
    output: str  # the hidden-state tensor (role "state")
    n_in: int
    hidden: int
    reuse_factor: int
    accum: str
    activation: str  # gate pre-activations = table inputs
    table: str  # gate values r, z, n (table outputs)
    w_ih: Const
    w_hh: Const
    b_ih: Const
    b_hh: Const
    sigmoid: str = "sigmoid"
    tanh: str = "tanh"
    op: Literal["gru"] = "gru"

    def products(self) -> int:
        return self.products_ih() + self.products_hh()

    def products_ih(self) -> int:
        return 3 * self.hidden * self.n_in

    def products_hh(self) -> int:
        return 3 * self.hidden * self.hidden

    def check(self, ir: IR, n_in: int) -> None:
        h = self.hidden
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
