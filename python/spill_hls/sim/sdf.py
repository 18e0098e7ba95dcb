"""The spill duty factor, SDF = mean(s)^2 / mean(s^2) = 1 / (1 + (std/mean)^2), per spill."""

from __future__ import annotations

import torch


def sdf(trace: torch.Tensor) -> torch.Tensor:
    """SDF of each spill of a (B, T) intensity trace (any positive scale), shape (B,).

    Differentiable; a spill with no beam at all has SDF 0.
    """
    if trace.dim() != 2:
        raise ValueError(f"sdf expects a (B, T) trace, got shape {tuple(trace.shape)}")
    m1 = trace.mean(dim=1)
    m2 = trace.square().mean(dim=1)
    return m1.square() / torch.clamp(m2, min=torch.finfo(trace.dtype).tiny)


def summarize(values: torch.Tensor) -> tuple[float, float]:
    """(mean, std) over spills of per-spill SDFs; std is the population std (ddof 0)."""
    v = values.detach().to(torch.float64).reshape(-1)
    return float(v.mean()), float(v.std(unbiased=False)) if v.numel() > 1 else 0.0
