"""PID controller on the error e = s - 1, with a clamped, conditionally integrating integrator.

Negative feedback: too much beam (e > 0) lowers the quadrupole current, moving the tune away
from the resonance. Gains may be vectors of length B, so a grid of gain triplets runs as one
batch (triplet i drives spill i).
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from spill_hls.controllers.base import TorchController, limit_action


class PIDController(TorchController):
    kind = "pid"

    def __init__(
        self,
        gp: float | torch.Tensor = 0.0,
        gi: float | torch.Tensor = 0.0,
        gd: float | torch.Tensor = 0.0,
        clip: float | None = None,
        integral_limit: float = 50.0,
    ) -> None:
        super().__init__(clip)
        if not integral_limit > 0:
            raise ValueError(f"integral_limit must be > 0, got {integral_limit}")
        self.integral_limit = float(integral_limit)

        def gain(v: float | torch.Tensor) -> nn.Parameter:
            return nn.Parameter(torch.as_tensor(v, dtype=torch.float32).reshape(-1).clone())

        self.gp, self.gi, self.gd = gain(gp), gain(gi), gain(gd)

    def reset_state(self, batch: int, device: torch.device, dtype: torch.dtype) -> None:
        self._integral = torch.zeros(batch, device=device, dtype=dtype)
        self._prev_e = torch.zeros(batch, device=device, dtype=dtype)

    def step_error(self, e: torch.Tensor) -> torch.Tensor:
        gp, gi, gd = (g.to(e.dtype) for g in (self.gp, self.gi, self.gd))
        candidate = torch.clamp(self._integral + e, -self.integral_limit, self.integral_limit)
        u = -(gp * e + gi * candidate + gd * (e - self._prev_e))
        # Anti-windup: keep the integrator where it was while the output saturates.
        saturated = (limit_action(u, self.clip) != u).detach()
        self._integral = torch.where(saturated, self._integral, candidate)
        self._prev_e = e
        return u

    def hyperparameters(self) -> dict[str, Any]:
        return {"integral_limit": self.integral_limit}

    def summary(self) -> str:
        if self.gp.numel() != 1:
            return f"PID(batch of {self.gp.numel()} gain triplets)"
        gp, gi, gd = self.gains()
        clip = "none" if self.clip is None else f"{self.clip:g} A"
        return f"PID(Gp={gp:.4g}, Gi={gi:.4g}, Gd={gd:.4g}, clip={clip}): 3 parameters"

    def gains(self) -> tuple[float, float, float]:
        """The gains of a single (non-batched) PID as plain floats."""
        return tuple(float(g.detach()[0]) for g in (self.gp, self.gi, self.gd))  # type: ignore[return-value]
