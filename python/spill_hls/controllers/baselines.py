"""The reference controllers: open loop (no correction), the oracle (knows the future), and a
replay of fixed actions (what the oracle is, and what diagnostics replay through the loop).

The oracle reads its own spill's future disturbance current I_n and cancels it at the tune:
a_k = -(I_n + tau_scr dI_n/dt), evaluated mid-cycle in the cycle where a_k takes effect (after the
latency); no causal controller can know this, so its SDF is the practical limit on this model.
"""

from __future__ import annotations

from typing import Any

import torch

from spill_hls.controllers.base import limit_action


class OpenLoop:
    """Zero action every cycle: the unregulated spill."""

    def reset(self, spills: Any) -> None:
        self._zero = torch.zeros(spills.size, device=spills.device, dtype=spills.dtype)

    def step(self, s: torch.Tensor) -> torch.Tensor:
        return self._zero


def oracle_actions(spills: Any) -> torch.Tensor:
    """(B, T) actions: a_k cancels the screened disturbance in cycle k + latency (0 after)."""
    cfg = spills.config
    cur = spills.current  # (B, T, M) at the sub-step centres
    m = cfg.substeps
    lo, hi = (m - 1) // 2, m // 2
    mid = 0.5 * (cur[:, :, lo] + cur[:, :, hi])
    if m > 1:
        slope = (cur[:, :, -1] - cur[:, :, 0]) / ((m - 1) * cfg.dt_sub)
    else:
        flat = cur.reshape(cur.shape[0], -1)
        slope = torch.gradient(flat, spacing=cfg.dt_sub, dim=1)[0].reshape(mid.shape)
    target = -(mid + cfg.tau_screen * slope)
    lag = cfg.latency
    out = torch.zeros_like(target)
    out[:, : cfg.cycles - lag] = target[:, lag:]
    return out


class Replay:
    """A fixed (B, T) action sequence, one column per tick, whatever the loop observes."""

    def __init__(self, actions: torch.Tensor | None = None) -> None:
        self._actions = actions

    def reset(self, spills: Any) -> None:
        self._k = 0

    def step(self, s: torch.Tensor) -> torch.Tensor:
        if self._actions is None:
            raise RuntimeError("this replay controller was built without actions")
        a = self._actions[:, self._k]
        self._k += 1
        return a


class Oracle(Replay):
    """Feed-forward of the spill's own future disturbance (reads it in reset)."""

    def __init__(self, clip: float | None = None) -> None:
        super().__init__()
        self.clip = clip

    def reset(self, spills: Any) -> None:
        self._actions = limit_action(oracle_actions(spills), self.clip)
        super().reset(spills)
