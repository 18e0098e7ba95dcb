"""GRU controller: the newest error and the previous action, embedded, into a GRU cell and a head.

The default architecture reproduces the paper's parameter counts (table 3): two bias-free
1 -> H embeddings (error, previous action) form a 2H-wide input to GRUCell(2H, H), and a
Linear(H, 1) head gives the action; 9H^2 + 9H + 1 parameters (2,449 at H = 16).
PyTorch gate order (r, z, n) and reset-after convention, which the HLS kernel mirrors.
`error_clip` = (lo, hi) clamps the error before it is embedded (the converted project's `clip`
layer): a burst of the intensity then cannot drive the network outside what it was trained on,
and the fixed-point datapath after it carries a bounded range.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch
from torch import nn

from spill_hls.controllers.base import TorchController, limit_action

SIZES = {"tiny": 16, "small": 32, "medium": 64, "large": 128}


class GRUController(TorchController):
    kind = "gru"

    def __init__(
        self, hidden: int = 16, clip: float | None = None, error_clip: Sequence[float] | None = None
    ) -> None:
        super().__init__(clip)
        if not (isinstance(hidden, int) and 1 <= hidden <= 1024):
            raise ValueError(f"hidden must be an integer in [1, 1024], got {hidden!r}")
        self.hidden = hidden
        self.error_clip = None if error_clip is None else _bounds(error_clip)
        self.embed_error = nn.Linear(1, hidden, bias=False)
        self.embed_action = nn.Linear(1, hidden, bias=False)
        self.cell = nn.GRUCell(2 * hidden, hidden)
        self.head = nn.Linear(hidden, 1)

    def reset_state(self, batch: int, device: torch.device, dtype: torch.dtype) -> None:
        self._h = torch.zeros(batch, self.hidden, device=device, dtype=dtype)
        self._prev_action = torch.zeros(batch, 1, device=device, dtype=dtype)

    def clamp_error(self, e: torch.Tensor) -> torch.Tensor:
        """The error as the network sees it: clamped to `error_clip` if set."""
        return e if self.error_clip is None else torch.clamp(e, *self.error_clip)

    def take_applied(self, applied: torch.Tensor) -> None:
        """The action actually applied this tick (another controller's, under DAgger) is the next
        tick's previous-action input."""
        self._prev_action = applied.unsqueeze(-1)

    def step_error(self, e: torch.Tensor) -> torch.Tensor:
        e = self.clamp_error(e)
        x = torch.cat([self.embed_error(e.unsqueeze(-1)), self.embed_action(self._prev_action)], -1)
        self._h = self.cell(x, self._h)
        a = self.head(self._h).squeeze(-1)
        self._prev_action = limit_action(a, self.clip).unsqueeze(-1)
        return a

    def hyperparameters(self) -> dict[str, Any]:
        if self.error_clip is None:
            return {"hidden": self.hidden}
        return {"hidden": self.hidden, "error_clip": list(self.error_clip)}


def _bounds(value: Sequence[float]) -> tuple[float, float]:
    """(lo, hi) with lo < hi, both finite."""
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"error_clip must be two numbers (lo, hi), got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"error_clip must be finite with lo < hi, got ({lo:g}, {hi:g})")
    return lo, hi
