"""The estimator's public calibration point (DESIGN.md) as an IR, with the published figures.

hls4ml GRU, 64 inputs, H = 64, ap_fixed<16,8>, reuse factor 64, Resource strategy, xcu50 at
5 ns; Vitis HLS estimate: about 74 to 75 cycles per time step, 576 DSP48E2, 56k LUT, 31k FF,
268 BRAM18K. The IR holds that layer alone (its input as an input tensor, the hidden state as
the output) at hls4ml's types: everything ap_fixed<16,8>, the accumulator too (hls4ml's RNN
accumulator falls back to the model default), tables of 1024 entries in ap_fixed<18,8>.
The weights are zeros unless given (at reuse factor 1 the estimate depends on their values).

`report_ir` builds the IR of one row of tests/data/synthesis_reports.json (the public hls4ml
reports the estimator is checked against) with `gru_layer_ir` or `dense_layer_ir`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from spill_hls.ir import IR, Const, Output, Target, Tensor, validate
from spill_hls.ir.ops.dense import Dense
from spill_hls.ir.ops.gru import GRU
from spill_hls.ir.precision import Precision, canonical
from spill_hls.ir.tables import build_table

#: The published figures (cycles: the middle of "74 to 75").
ANCHOR = {"latency_cycles": 74.5, "dsp": 576, "lut": 56_000, "ff": 31_000, "bram": 268}


#: The public synthesis reports (hls4ml GRU cells and dense layers) with their sources.
REPORTS = Path(__file__).resolve().parent.parent / "tests" / "data" / "synthesis_reports.json"


def _zeros(shape: list[int], precision: str) -> Const:
    n = math.prod(shape)
    return Const(shape=list(shape), precision=precision, source=[0.0] * n, raw=[0] * n)


def _words(shape: list[int], precision: str, raw: list[int] | None) -> Const:
    if raw is None:
        return _zeros(shape, precision)
    lsb = Precision.parse(precision).lsb
    return Const(shape=list(shape), precision=precision, source=[r * lsb for r in raw], raw=list(raw))


def _transposed(raw: list[int] | None, n_rows: int, n_cols: int) -> list[int] | None:
    """A Keras kernel [n_cols, n_rows] (hls4ml's weight order) as the IR's row-major [n_rows, n_cols]."""
    if raw is None:
        return None
    return [raw[j * n_rows + i] for i in range(n_rows) for j in range(n_cols)]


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
    recurrent_reuse_factor: int | None = None,
    w_ih: list[int] | None = None,
    w_hh: list[int] | None = None,
) -> IR:
    """One GRU layer as an IR (the anchor by default); sizes, types, W_hh's reuse factor and the raw
    weight words (row-major [3H, n_in] and [3H, H]; default zeros) are parameters."""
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
        build_table("sigmoid", table_size, 8.0, "round", Precision.parse(p), Precision.parse(tab)),
        build_table("tanh", table_size, 4.0, "round", Precision.parse(p), Precision.parse(tab)),
    ]
    cell = GRU(
        name="cell",
        inputs=["x"],
        output="h",
        n_in=n_in,
        hidden=h,
        reuse_factor=reuse_factor,
        recurrent_reuse_factor=recurrent_reuse_factor,
        accum=acc,
        activation=p,
        table=tab,
        w_ih=_words([3 * h, n_in], p, w_ih),
        w_hh=_words([3 * h, h], p, w_hh),
        b_ih=_zeros([3 * h], p),
        b_hh=_zeros([3 * h], p),
    )
    return _one_layer_ir(f"gru_{n_in}x{h}", "gru", p, tensors, cell, tables, part, clock_period_ns)


def _one_layer_ir(
    name: str,
    kind: str,
    p: str,
    tensors: list[Tensor],
    layer: Any,
    tables: list[Any],
    part: str,
    clock_period_ns: float,
) -> IR:
    """An IR of one layer at precision `p`, its output (the layer's) clipped to the 80 A rail."""
    out = Precision.parse(p)
    bound = min(80.0, out.max_value)
    ir = IR(
        name=name,
        kind=kind,
        input_precision=p,
        tensors=tensors,
        layers=[layer],
        tables=tables,
        output=Output(source=layer.output, precision=p, bound=bound, bound_raw=int(bound / out.lsb)),
        target=Target(part=part, clock_period_ns=clock_period_ns),
    )
    validate(ir)
    return ir


def dense_layer_ir(
    n_in: int,
    n_out: int,
    precision: str = "ap_fixed<16,6>",
    reuse_factor: int = 1,
    part: str = "xcu250-figd2104-2L-e",
    clock_period_ns: float = 5.0,
    w: list[int] | None = None,
) -> IR:
    """One dense layer (no activation) as an IR, everything at `precision` as in hls4ml's default."""
    p = canonical(precision)
    layer = Dense(
        name="dense",
        inputs=["x"],
        output="y",
        n_in=n_in,
        n_out=n_out,
        activation="linear",
        reuse_factor=reuse_factor,
        accum=p,
        weight=_words([n_out, n_in], p, w),
        bias=_zeros([n_out], p),
    )
    tensors = [
        Tensor(name="e", size=1, precision=p, role="input"),
        Tensor(name="x", size=n_in, precision=p, role="input"),
        Tensor(name="y", size=n_out, precision=p, role="output"),
    ]
    return _one_layer_ir(f"dense_{n_in}x{n_out}", "tcn", p, tensors, layer, [], part, clock_period_ns)


#: The raw word standing in for a weight a report does not publish: 3 CSD digits, so a DSP product.
UNKNOWN_WEIGHT = 21

#: Parts of the reports the estimator has no entry for, mapped to one of the same family (only the
#: family's DSP and block-RAM primitives enter the counts).
PART_FAMILY = {
    "xcu280": "xcu250-figd2104-2L-e",
    "xcvu13p": "xcu250-figd2104-2L-e",
    "xcu250": "xcu250-figd2104-2L-e",
    "xc7vx690t": "xc7z020clg400-1",
}


def report_rows() -> list[dict[str, Any]]:
    return json.loads(REPORTS.read_text())["rows"]


def report_part(row: dict[str, Any]) -> str:
    return next(v for k, v in PART_FAMILY.items() if row["part"].lower().startswith(k))


def report_ir(row: dict[str, Any]) -> IR:
    """The IR of one report row: its sizes, precision, reuse factors and (reuse factor 1) weights."""
    ws = dict(row["weights"] or {})
    part, clock = report_part(row), row["clock_ns"]
    if row["reuse_factor"] == 1 and not ws:  # weights not published (hls4ml CI: a random Keras init):
        n = row["n_in"] * row["n_out"]  # taken as needing a DSP each (21 = 10101b: 3 CSD digits)
        ws = {"w": [UNKNOWN_WEIGHT] * n}
    if row["kind"] == "gru":
        h, n_in = row["hidden"], row["n_in"]
        return gru_layer_ir(
            n_in=n_in,
            hidden=h,
            precision=row["precision"],
            reuse_factor=row["reuse_factor"],
            recurrent_reuse_factor=row["recurrent_reuse_factor"],
            part=part,
            clock_period_ns=clock,
            w_ih=_transposed(ws.get("w_ih"), 3 * h, n_in),
            w_hh=_transposed(ws.get("w_hh"), 3 * h, h),
        )
    return dense_layer_ir(
        row["n_in"],
        row["n_out"],
        row["precision"],
        row["reuse_factor"],
        part,
        clock,
        _transposed(ws.get("w"), row["n_out"], row["n_in"]),
    )


def report_estimate(row: dict[str, Any]) -> dict[str, float]:
    """The hls4ml-layout estimate of one row, in the published figures' keys."""
    from spill_hls.estimate.estimate import estimate

    e = estimate(
        report_ir(row),
        layout="hls4ml",
        strategy=row["strategy"],
        clock_uncertainty=row["uncertainty_ns"] / row["clock_ns"],
    )
    return {"cycles": e.latency_cycles, "dsp": e.dsp, "lut": e.lut, "ff": e.ff, "bram18k": e.bram}


def published(row: dict[str, Any]) -> dict[str, float]:
    """The row's published figures (cycles: the middle of the min-max range)."""
    p = row["published"]
    return {
        "cycles": (p["cycles_min"] + p["cycles_max"]) / 2,
        "dsp": p["dsp"],
        "lut": p["lut"],
        "ff": p["ff"],
        "bram18k": p["bram18k"],
    }
