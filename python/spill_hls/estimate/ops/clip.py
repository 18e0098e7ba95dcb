"""The estimator's rule for clip (firmware/ops/clip.h): two compares and a mux per entry, no DSP."""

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
from spill_hls.ir.ops.clip import Clip


def estimate(c: Ctx, ly: Clip) -> LayerEstimate:
    acc = Acc()
    x = c.ir.tensor(ly.inputs[0]).precision
    y = c.ir.tensor(ly.output).precision
    w = add_width(x, y)  # the compares align x and the bounds
    # per entry: two compares against lo and hi (in parallel), then a three-way mux into y
    acc.lut += ly.n_in * (2 * w + y.width)
    acc.ff += ly.n_in * y.width
    path = CyclePath(c.usable)
    path.comb(t_add(w))
    path.comb(T_MUX_NS)
    acc.notes.append(f"clamp of {ly.n_in} entries to [lo, hi]: two {w}-bit compares and a mux each, no DSP")
    return finish(ly.name, ly.op, acc, path)
