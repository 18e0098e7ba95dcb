"""The paper's training losses on closed-loop traces: L_SL, and PID+GD's composite loss terms."""

from __future__ import annotations

import torch

from spill_hls.sim.sdf import sdf


def sl_loss(intensity: torch.Tensor) -> torch.Tensor:
    """L_SL = mean |I_corr - 1| over spills and cycles (GRU+SL, TCN+SL)."""
    return (intensity - 1.0).abs().mean()


def sdf_loss(intensity: torch.Tensor) -> torch.Tensor:
    """1 - mean SDF of the batch: the evaluation metric itself (variance-based, unlike L_SL's L1)."""
    return 1.0 - sdf(intensity).mean()


def spill_loss(intensity: torch.Tensor, scale: float) -> torch.Tensor:
    """L_spill = mean tanh(|I_corr - 1| / C): bounded, smooth deviation from a flat spill."""
    return torch.tanh((intensity - 1.0).abs() / scale).mean()


def surrogate_loss(intensity: torch.Tensor) -> torch.Tensor:
    """L_surrogate = mean over spills of log(1 + sigma^2), sigma^2 the variance of each spill."""
    return torch.log1p(intensity.var(dim=-1, unbiased=False)).mean()


def reg_loss(gains: torch.Tensor, previous: torch.Tensor) -> torch.Tensor:
    """L_reg = sum |G - G_prev|: penalises the change of the gains between optimiser steps."""
    return (gains - previous).abs().sum()
