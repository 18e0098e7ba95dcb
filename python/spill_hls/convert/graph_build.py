"""A user's network (GraphController) -> IR layers: each graph layer becomes the IR op that computes it.

linear -> `dense` (or, reading an error window, a `conv1d_stream` whose line buffer is the
window), gru -> `gru`, conv1d -> `conv1d_stream`, clamp -> `clip`, add -> a `dense` of weights
[I I]. The previous action, when the graph reads it, joins the error through the two `clip`
layers of a feedback TCN (one precision that holds both exactly). Layers keep the user's names,
so `LayerName:` entries of a config use them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from spill_hls.controllers.graph import GraphController
from spill_hls.convert.frontend import _Builder, _feedback_inputs, _gru_cell, _linear
from spill_hls.convert.precision import resolve_accum
from spill_hls.errors import SpillHlsError
from spill_hls.ir.ops.conv1d_stream import Conv1DStream, buffer_length
from spill_hls.ir.precision import Precision


def build_graph(c: GraphController, b: _Builder) -> tuple[list[Any], list[Any], str, str | None]:
    """(layers, tables, the output's source tensor, the feedback tensor) of a graph controller."""
    a_prev = b.tensor("a_prev", 1, b.out, "state") if c.prev_action else None
    layers: list[Any] = []
    features = ["e"]
    if a_prev is not None:
        layers = list(_feedback_inputs(b, a_prev))
        features = [ly.output for ly in layers]
    values: dict[str, list[str]] = {"input": features}
    tables: dict[str, Any] = {}
    for spec in c.specs:
        name, op = spec["name"], spec["op"]
        final = name == c.output
        reads = [t for s in spec["inputs"] for t in values[s]]
        if c.history > 1 and "input" in spec["inputs"]:
            if op != "linear" or spec["inputs"] != ["input"]:
                raise SpillHlsError(
                    f"{name}: with an error window (history {c.history}) the window is read by "
                    "linear layers only"
                )
            ly = _window_dense(c, b, spec, features, final)
        elif op == "linear":
            lin = c.module(name, torch.nn.Linear)
            ly = b.dense(name, lin, reads, spec.get("activation", "linear"), final)
        elif op == "gru":
            cell = c.module(name, torch.nn.GRUCell)
            ly, new = _gru_cell(
                b, cell, reads, cell.input_size, cell.weight_ih, f"{name}.weight_ih", name, f"{name}_h"
            )
            for tb in new:
                if tb.name in tables and tables[tb.name] != tb:
                    raise SpillHlsError(
                        f"{name}: a second GRU needs other {tb.name} tables; give both one precision"
                    )
                tables[tb.name] = tb
        elif op == "conv1d":
            conv = c.module(name, torch.nn.Conv1d)
            ly = _conv(
                b, name, reads, conv.weight, _bias(conv), int(conv.dilation[0]), spec["activation"], final
            )
        elif op == "clamp":
            ly = _clamp(b, name, reads, spec.get("lo"), spec.get("hi"))
        else:  # add: y = x[:n] + x[n:]
            n = sum(t.size for t in b.tensors if t.name in reads) // 2
            ones = torch.cat([torch.eye(n, dtype=torch.float64)] * 2, 1)
            ly = b.dense(name, _linear(ones), reads, "linear", final)
        layers.append(ly)
        values[name] = [ly.output]
    return layers, list(tables.values()), values[c.output][0], a_prev


def _window_dense(
    c: GraphController, b: _Builder, spec: dict[str, Any], features: list[str], final: bool
) -> Any:
    """A linear layer on [error window (N, oldest first), previous action]: a conv1d_stream of
    kernel N whose line buffer holds the window (and, for the action channel, only the newest
    tap is weighted)."""
    lin = c.module(spec["name"], torch.nn.Linear)
    n, w = c.history, lin.weight.detach().double()
    weight = torch.zeros(w.shape[0], len(features), n, dtype=torch.float64)
    weight[:, 0, :] = w[:, :n]
    if c.prev_action:
        weight[:, 1, n - 1] = w[:, n]
    bias = torch.zeros(w.shape[0], dtype=torch.float64) if lin.bias is None else lin.bias.detach().double()
    return _conv(b, spec["name"], features, weight, bias, 1, spec.get("activation", "linear"), final)


def _conv(
    b: _Builder,
    name: str,
    inputs: list[str],
    weight: torch.Tensor,
    bias: torch.Tensor,
    dilation: int,
    activation: str,
    final: bool,
) -> Conv1DStream:
    cfg = b.cfg
    c_out, c_in, k = weight.shape
    x_p = b.tensors_by_name(inputs)
    buf = b.tensor(f"{name}_buf", c_in * buffer_length(k, dilation), x_p, "state")
    w_p, b_p = cfg.precision_for(name, "weight"), cfg.precision_for(name, "bias")
    accum = resolve_accum(cfg, name, [([(w_p, x_p, c_in * k)], b_p)], b.warnings)
    out = b.tensor(f"{name}_out", c_out, b.result(name, final), "activation")
    return Conv1DStream(
        name=name,
        inputs=inputs,
        output=out,
        buffer=buf,
        c_in=c_in,
        c_out=c_out,
        kernel_size=k,
        dilation=dilation,
        activation=activation,
        reuse_factor=cfg.reuse_for(name),
        accum=accum,
        weight=b.const(weight, [c_out, c_in, k], w_p, f"{name}.weight"),
        bias=b.const(bias, [c_out], b_p, f"{name}.bias"),
    )


def _clamp(b: _Builder, name: str, reads: list[str], lo: float | None, hi: float | None) -> Any:
    """clip on one tensor; an open end is the result precision's own end (ReLU: lo 0)."""
    if len(reads) != 1:
        raise SpillHlsError(f"{name}: a clamp reads one value, not a concatenation of {len(reads)}")
    chosen = b.cfg.explicit(name, "activation")
    p = b.tensors_by_name(reads) if chosen is None else Precision.parse(chosen)
    lo_v = p.min_value if lo is None else max(float(lo), p.min_value)
    hi_v = p.max_value if hi is None else min(float(hi), p.max_value)
    return b.clip(name, reads[0], float(np.float64(lo_v)), float(np.float64(hi_v)))


def _bias(conv: torch.nn.Conv1d) -> torch.Tensor:
    return conv.bias if conv.bias is not None else torch.zeros(conv.out_channels)
