"""B spills stepped one cycle at a time for the Gymnasium envs, on the project's one spill model.

Step k runs control cycle k with the action given at step k-1 (zero at step 0), exactly as
`spill_hls.loop.run_loop` does, so an agent in the env sees the dynamics a controller in the
loop sees. 430 steps per spill; the observation is the newest `history` samples, oldest first,
with the nominal intensity 1 standing in before the first sample.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from spill_hls.sim import SpillBatch, SpillConfig, SpillModel
from spill_hls.sim.sdf import sdf


def finite_actions(actions: object, n: int) -> np.ndarray:
    """`actions` as n float64 values; NaN refused (ValueError), since np.clip keeps it and it would
    poison the rest of the spill (L10). +-inf is kept: the env clips it to the bound."""
    a = np.asarray(actions, dtype=np.float64).reshape(n)
    if np.isnan(a).any():
        raise ValueError(f"actions must be numbers, got NaN in {np.isnan(a).sum()} of {n}")
    return a


class SpillEpisodes:
    """The state of B spills in progress and their sample history."""

    def __init__(self, config: SpillConfig, history: int) -> None:
        if isinstance(history, bool) or not isinstance(history, int) or not 1 <= history <= config.cycles:
            raise ValueError(f"history must be an integer in [1, {config.cycles}], got {history!r}")
        self.config, self.history = config, history
        self.model = SpillModel(config, dtype=torch.float64)
        self.samples: list[torch.Tensor] = []

    def start(self, seeds: Sequence[int]) -> np.ndarray:
        self.spills = SpillBatch.draw(list(seeds), self.config, dtype=torch.float64)
        self.state = self.model.initial_state(self.spills)
        self.pending = torch.zeros(len(seeds), dtype=torch.float64)
        self.samples = []
        return self.observation()

    @property
    def cycle(self) -> int:
        return len(self.samples)

    @property
    def done(self) -> bool:
        return self.cycle >= self.config.cycles

    def advance(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Run the next cycle with the previous action; queue `action`; return (obs, s)."""
        with torch.no_grad():
            s = self.model.step(self.state, self.pending)
        self.pending = torch.as_tensor(np.asarray(action, dtype=np.float64).reshape(-1))
        self.samples.append(s)
        return self.observation(), s.numpy()

    def observation(self) -> np.ndarray:
        b = self.spills.size
        recent = self.samples[-self.history :]
        pad = [torch.ones(b, dtype=torch.float64)] * (self.history - len(recent))
        return torch.stack(pad + recent, 1).numpy().astype(np.float32)

    def sdf(self) -> np.ndarray:
        return sdf(torch.stack(self.samples, 1)).numpy()
