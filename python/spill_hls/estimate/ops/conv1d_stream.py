"""The estimator's rule for conv1d_stream (firmware/ops/conv1d_stream.h): a dense product over the
line buffer's taps, and the buffer in registers (complete partition); hls4ml has no such layer."""

from __future__ import annotations

from spill_hls.estimate.primitives import Acc, Ctx, LayerEstimate, weight_layer
from spill_hls.ir.ops.conv1d_stream import Conv1DStream


def estimate(c: Ctx, ly: Conv1DStream) -> LayerEstimate:
    acc = Acc()
    x = c.ir.tensor(ly.inputs[0]).precision
    acc.ff += ly.c_in * ly.buffer_length * x.width  # the line buffer: complete partition -> registers
    return weight_layer(c, acc, ly, ly.weight, ly.accum, ly.activation, ly.c_in * ly.kernel_size, ly.c_out)
