"""The estimator's public calibration point (DESIGN.md) as an IR, with the published figures.

hls4ml GRU, 64 inputs, H = 64, ap_fixed<16,8>, reuse factor 64, Resource strategy, xcu50 at
5 ns; Vitis HLS estimate: about 74 to 75 cycles per time step, 576 DSP48E2, 56k LUT, 31k FF,
268 BRAM18K. The IR holds that layer alone (its input as an input tensor, the hidden state as
the output) at hls4ml's types: everything ap_fixed<16,8>, the accumulator too (hls4ml's RNN
accumulator falls back to the model default), tables of 1024 entries in ap_fixed<18,8>.
The weights are zeros: the estimate depends on shapes and types only.
"""

from __future__ import annotations

import math

from spill_hls.ir import GRU, IR, Const, Output, Target, Tensor, validate
from spill_hls.ir.precision import Precision, canonical
from spill_hls.ir.tables import build_table

#: The published figures (cycles: the middle of "74 to 75").
ANCHOR = {"latency_cycles": 74.5, "dsp": 576, "lut": 56_000, "ff": 31_000, "bram": 268}


def _zeros(shape: list[int], precision: str) -> Const:
    n = math.prod(shape)
    return Const(shape=list(shape), precision=precision, source=[0.0] * n, raw=[0] * n)


def gru_layer_ir(
    n_in: int = 64,
    hidden: int = 64,
    precision: str = "ap_fixed<16,8>",
    accum: str | None = None,
    table: str = "ap_fixed<18,8>",
    reuse_factor: int = 64,
    part: str = "xcu50-fsvh2104-2-e",
    clock_period_ns: float = 5.0,
    table_size: int = 1024,
) -> IR:
    """One GRU layer as an IR (the anchor by default); sizes and types are parameters for tests."""
    p = canonical(precision)
    acc = canonical(accum or precision)
    tab = canonical(table)
    h = hidden
    tensors = [
        Tensor(name="e", size=1, precision=p, role="input"),
        Tensor(name="x", size=n_in, precision=p, role="input"),
        Tensor(name="h", size=h, precision=p, role="state"),
    ]
    tables = [
        build_table("sigmoid", table_size, 8.0, "round", p, tab),
        build_table("tanh", table_size, 4.0, "round", p, tab),
    ]
    cell = GRU(
        name="cell",
        inputs=["x"],
        output="h",
        n_in=n_in,
        hidden=h,
        reuse_factor=reuse_factor,
        accum=acc,
        activation=p,
        table=tab,
        w_ih=_zeros([3 * h, n_in], p),
        w_hh=_zeros([3 * h, h], p),
        b_ih=_zeros([3 * h], p),
        b_hh=_zeros([3 * h], p),
    )
    out = Precision.parse(p)
    bound = min(80.0, out.max_value)
    ir = IR(
        name=f"gru_{n_in}x{h}",
        kind="gru",
        input_precision=p,
        tensors=tensors,
        layers=[cell],
        tables=tables,
        output=Output(source="h", precision=p, bound=bound, bound_raw=int(bound / out.lsb)),
        target=Target(part=part, clock_period_ns=clock_period_ns),
    )
    validate(ir)
    return ir
