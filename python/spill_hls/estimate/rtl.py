"""The RTL backend's cost model: LUTs and FFs of a da4ml design from its operations (bits of
adder-graph nodes, of multiplexers and quantisers, of elementwise products, of table entries),
with coefficients fitted on yosys's counts of generated designs (bench/fit_rtl_cost.py writes
rtl_cost.json beside this module, with its fit set and its error on designs it was not fitted on).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

#: The fitted coefficients and their provenance (absent until bench/fit_rtl_cost.py has run).
COEFFICIENTS = Path(__file__).resolve().parent / "rtl_cost.json"
#: The features of the LUT model, in the coefficients' order.
LUT_FEATURES = ("add_bits", "mux_bits", "quant_bits", "mul_bits", "table_bits", "one")
FF_FEATURES = ("reg_bits", "state_bits", "one")


def _width(q: Any) -> int:
    from da4ml.types import minimal_kif

    return max(0, int(sum(minimal_kif(q))))


def features(comb: Any, reg_bits: int, state_bits: int) -> dict[str, float]:
    """What the model reads of a traced tick (da4ml CombLogic) and its pipeline's registers."""
    f = dict.fromkeys(("add_bits", "mux_bits", "quant_bits", "mul_bits", "table_bits"), 0.0)
    ops = comb.ops
    for op in ops:
        w = _width(op.qint)
        if op.opcode in (0, 1, 4):
            f["add_bits"] += w
        elif abs(op.opcode) == 6:
            f["mux_bits"] += w
        elif abs(op.opcode) in (2, 3):
            f["quant_bits"] += w
        elif op.opcode == 7:
            f["mul_bits"] += _width(ops[op.id0].qint) * _width(ops[op.id1].qint)
        elif op.opcode == 8:
            f["table_bits"] += (1 << min(_width(ops[op.id0].qint), 30)) * w
    f.update(reg_bits=float(reg_bits), state_bits=float(state_bits), one=1.0)
    return f


def fit_nonnegative(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least squares with coefficients >= 0 (a feature whose coefficient would be negative is
    dropped and the rest refitted): costs add, none subtracts."""
    active = list(range(x.shape[1]))
    while True:
        c = np.zeros(x.shape[1])
        if active:
            c[active] = np.linalg.lstsq(x[:, active], y, rcond=None)[0]
        neg = [j for j in active if c[j] < 0]
        if not neg:
            return c
        active.remove(min(neg, key=lambda j: c[j]))


def load() -> dict[str, Any] | None:
    """The fitted model, or None before any fit."""
    if not COEFFICIENTS.is_file():
        return None
    return json.loads(COEFFICIENTS.read_text(encoding="utf-8"))


def predict(f: dict[str, float], model: dict[str, Any] | None = None) -> dict[str, float] | None:
    """{lut, ff} of a design of features `f`, or None before any fit."""
    m = model if model is not None else load()
    if m is None:
        return None
    lut = sum(c * f[k] for k, c in zip(LUT_FEATURES, m["lut"], strict=True))
    ff = sum(c * f[k] for k, c in zip(FF_FEATURES, m["ff"], strict=True))
    return {"lut": float(lut), "ff": float(ff)}
