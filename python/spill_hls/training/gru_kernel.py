"""A one-layer GRU over whole sequences through the C++ kernel, as a differentiable torch op.

torch.nn.GRU's equations and gate order from h_0 = 0, so `gru_sequence` can replace it in
teacher-forced training. On the CPU in float32 the whole recurrence, forward and backward with
the weight gradients, runs in cpp/training/gru_sequence.hpp: one loop over the ticks for eight
sequences at a time (one per SIMD lane), instead of a dozen ATen calls per tick forward and more
backward (bench/results/training_speed.md). Elsewhere (CUDA, float64) it is torch.nn.GRU.
"""

from __future__ import annotations

import os
from typing import Any

import torch
from torch import nn
from torch.func import functional_call

from spill_hls import _core
from spill_hls.training.common import kernel_threads


def kernel_applies(x: torch.Tensor) -> bool:
    """Whether the C++ kernel runs for this input: CPU float32, unless SPILL_HLS_GRU_KERNEL=0
    (torch.nn.GRU then, as on CUDA and in float64)."""
    enabled = os.environ.get("SPILL_HLS_GRU_KERNEL", "1") != "0"
    return enabled and x.device.type == "cpu" and x.dtype == torch.float32


def _arrays(*tensors: torch.Tensor) -> list[Any]:
    return [t.detach().contiguous().numpy() for t in tensors]


class _GRUSequence(torch.autograd.Function):
    """hs (B, T, H) of one GRU layer over x (B, T, I) from h_0 = 0, with the kernel's backward."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor, *weights: torch.Tensor) -> torch.Tensor:
        arrays = _arrays(x, *weights)
        threads = kernel_threads()
        hs, cache = _core.training.gru_forward(*arrays, threads=threads)
        ctx.arrays = (arrays, cache, threads)
        return torch.from_numpy(hs)

    @staticmethod
    def backward(ctx: Any, dhs: torch.Tensor) -> tuple[torch.Tensor, ...]:
        (x, *weights), cache, threads = ctx.arrays
        del ctx.arrays  # the cache is as large as the outputs: free it with the graph
        grads = _core.training.gru_backward(dhs.contiguous().numpy(), x, cache, *weights, threads=threads)
        return tuple(torch.from_numpy(g) for g in grads)


def gru_sequence(
    x: torch.Tensor, w_ih: torch.Tensor, w_hh: torch.Tensor, b_ih: torch.Tensor, b_hh: torch.Tensor
) -> torch.Tensor:
    """Hidden states (B, T, H) of a one-layer GRU over x (B, T, I) from h_0 = 0.

    The weights are torch.nn.GRU's (weight_ih_l0 (3H, I), weight_hh_l0 (3H, H) and the biases);
    gradients reach all of them and x.
    """
    if not kernel_applies(x):
        gru = nn.GRU(x.shape[-1], w_hh.shape[1], batch_first=True).to(x)
        params = {"weight_ih_l0": w_ih, "weight_hh_l0": w_hh, "bias_ih_l0": b_ih, "bias_hh_l0": b_hh}
        out, _ = functional_call(gru, params, (x,))
        return out
    hs: torch.Tensor = _GRUSequence.apply(x, w_ih, w_hh, b_ih, b_hh)
    return hs
