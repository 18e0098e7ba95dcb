"""The estimator's rules for dense: spill-hls's kernel (firmware/ops/dense.h) and hls4ml's dense call."""

from __future__ import annotations

from spill_hls.estimate.hls4ml import Matvec, dense_module, module
from spill_hls.estimate.primitives import Acc, Ctx, LayerEstimate, weight_layer
from spill_hls.ir.ops.dense import Dense


def estimate(c: Ctx, ly: Dense) -> LayerEstimate:
    return weight_layer(c, Acc(), ly, ly.weight, ly.accum, ly.activation, ly.n_in, ly.n_out)


def hls4ml(c: Ctx, ly: Dense, strategy: str) -> LayerEstimate:
    acc = Acc()
    x = c.ir.tensor(ly.inputs[0]).precision
    w = ly.weight.precision
    a = ly.accum
    mv = Matvec(ly.name, ly.n_in, ly.n_out, ly.reuse_factor, w.width, x.width, a.width, ly.weight.raw)
    cycles = dense_module(c, acc, mv, strategy)
    return module(ly.name, ly.op, acc, cycles)
