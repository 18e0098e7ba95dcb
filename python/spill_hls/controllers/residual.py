"""A GRU residual on the harmonic observer: the observer acts, a small GRU corrects it.

The observer carries the structure (transit inverse, separatrix, censored harmonic regression);
the GRU sees the error, the observer's action and its own previous output and adds a correction
through a head scaled down at the start (`head_scale`), so training starts from the observer. The
observer is fixed (no gradient flows through it); it replays the action actually applied.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from spill_hls.controllers.base import TorchController, limit_action
from spill_hls.controllers.observer import HarmonicObserver

#: Amperes per unit of the network's observer-action input (actions are a few A).
ACTION_SCALE = 4.0


class ObserverResidual(TorchController):
    kind = "observer-gru"

    def __init__(
        self,
        observer: dict[str, Any] | HarmonicObserver | None = None,
        hidden: int = 16,
        head_scale: float = 0.1,
        clip: float | None = None,
    ) -> None:
        super().__init__(clip)
        if not (isinstance(hidden, int) and 1 <= hidden <= 1024):
            raise ValueError(f"hidden must be an integer in [1, 1024], got {hidden!r}")
        if isinstance(observer, dict):
            observer = HarmonicObserver(**observer, clip=clip)
        self.observer = observer or HarmonicObserver(clip=clip)
        self.hidden, self.head_scale = hidden, float(head_scale)
        self.embed = nn.Linear(3, 3 * hidden, bias=False)  # [error, observer action, previous]
        self.cell = nn.GRUCell(3 * hidden, hidden)
        self.head = nn.Linear(hidden, 1)
        with torch.no_grad():
            self.head.weight.mul_(self.head_scale)
            self.head.bias.zero_()

    def reset(self, spills: Any) -> None:
        self.observer.check_spills(spills)
        super().reset(spills)

    def reset_state(self, batch: int, device: torch.device, dtype: torch.dtype) -> None:
        self.observer.reset_state(batch, device, dtype)
        self._h = torch.zeros(batch, self.hidden, device=device, dtype=dtype)
        self._prev = torch.zeros(batch, device=device, dtype=dtype)

    def step_error(self, e: torch.Tensor) -> torch.Tensor:
        a = self.propose(e + 1.0, keep_graph=True)
        self.commit(a)
        return a

    def propose(self, s: torch.Tensor, keep_graph: bool = False) -> torch.Tensor:
        """The action for the newest sample s_k, the observer's plus the network's correction.

        Call `commit` with the action actually applied before the next sample (as for the
        observer): so the residual controller can teach a student that acts in its place.
        """
        e = s - 1.0
        base = self.observer.propose(s).to(s.dtype)
        x = torch.stack([e, base / ACTION_SCALE, self._prev / ACTION_SCALE], -1)
        self._pending = self.cell(self.embed(x), self._h)
        a = base + self.head(self._pending).squeeze(-1)
        return a if keep_graph else a.detach()

    def commit(self, applied: torch.Tensor) -> None:
        """Advance the observer and the network with the action applied to the plant."""
        applied = limit_action(applied, self.clip)
        self.observer.commit(applied)
        self._h, self._prev = self._pending, applied

    def hyperparameters(self) -> dict[str, Any]:
        obs = self.observer.hyperparameters()
        return {"observer": obs, "hidden": self.hidden, "head_scale": self.head_scale}

    def summary(self) -> str:
        n = sum(p.numel() for p in self.parameters())
        constants = self.observer.parameter_count()
        return f"OBSERVER + residual GRU-{self.hidden}: {constants} constants, {n:,} weights"
