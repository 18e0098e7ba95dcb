"""The estimator's rule for pid (firmware/ops/pid.h): three gain products, the integrator and its clamp."""

from __future__ import annotations

from spill_hls.estimate.primitives import (
    T_MUX_NS,
    Acc,
    Ctx,
    CyclePath,
    LayerEstimate,
    add_width,
    finish,
    t_add,
)
from spill_hls.ir.ops.pid import PID


def estimate(c: Ctx, ly: PID) -> LayerEstimate:
    acc = Acc()
    e = c.ir.tensor(ly.inputs[0]).precision
    st = c.ir.tensor(ly.integral).precision
    g = ly.gains.precision
    a = ly.accum
    out = c.ir.tensor(ly.output).precision
    de = e.width + 1
    for wx in (e.width, st.width, de):
        acc.multipliers_of(1, g.width, wx, c.fam)
    s = add_width(st, e)
    # integrator add, its clamp (2 compares + mux), e - prev_e, two accumulator adds, the negation,
    # the anti-windup compares against the bound
    acc.lut += s + 3 * st.width + de + 2 * a.width + out.width + 2 * out.width
    acc.ff += st.width + e.width + out.width
    path = CyclePath(c.usable)
    path.comb(t_add(s))
    path.comb(t_add(s))
    path.comb(T_MUX_NS)
    c.mult(path, g.width, max(e.width, st.width, de))
    path.comb(t_add(a.width))
    path.comb(t_add(a.width))
    path.comb(t_add(out.width))
    path.comb(t_add(out.width))
    acc.notes.append(f"three gain products, one multiplier each, pipelined at II = {ly.reuse_factor}")
    return finish(ly.name, ly.op, acc, path)
