"""GRU controller: the newest error and the previous action, embedded, into a GRU cell and a head.

The default architecture reproduces the paper's parameter counts (table 3): two bias-free
1 -> H embeddings (error, previous action) form a 2H-wide input to GRUCell(2H, H), and a
Linear(H, 1) head gives the action; 9H^2 + 9H + 1 parameters (2,449 at H = 16).
PyTorch gate order (r, z, n) and reset-after convention, which the HLS kernel mirrors.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from spill_hls.controllers.base import TorchController, limit_action

SIZES = {"tiny": 16, "small": 32, "medium": 64, "large": 128}


class GRUController(TorchController):
    kind = "gru"

    def __init__(self, hidden: int = 16, clip: float | None = None) -> None:
        super().__init__(clip)
        if not (isinstance(hidden, int) and 1 <= hidden <= 1024):
            raise ValueError(f"hidden must be an integer in [1, 1024], got {hidden!r}")
        self.hidden = hidden
        self.embed_error = nn.Linear(1, hidden, bias=False)
        self.embed_action = nn.Linear(1, hidden, bias=False)
        self.cell = nn.GRUCell(2 * hidden, hidden)
        self.head = nn.Linear(hidden, 1)

    def reset_state(self, batch: int, device: torch.device, dtype: torch.dtype) -> None:
        self._h = torch.zeros(batch, self.hidden, device=device, dtype=dtype)
        self._prev_action = torch.zeros(batch, 1, device=device, dtype=dtype)

    def step_error(self, e: torch.Tensor) -> torch.Tensor:
        x = torch.cat([self.embed_error(e.unsqueeze(-1)), self.embed_action(self._prev_action)], -1)
        self._h = self.cell(x, self._h)
        a = self.head(self._h).squeeze(-1)
        self._prev_action = limit_action(a, self.clip).unsqueeze(-1)
        return a

    def hyperparameters(self) -> dict[str, Any]:
        return {"hidden": self.hidden}
