"""`spill_hls/Spill-v0`: one Mu2e spill as a Gymnasium environment.

Observation: the newest normalised intensity (or a window of the newest `history` samples);
action: amperes added to the quadrupole ramp, in Box(-c_clip, c_clip); reward -|s - 1| per
0.1 ms step; 430 steps; `info["sdf"]` when the spill ends. `reset(seed=n)` runs spill n (its
disturbance is a pure function of n); a reset without a seed draws the next training spill from
the env's generator.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from spill_hls.controllers.base import RAIL_AMPS
from spill_hls.envs.episodes import SpillEpisodes, finite_actions
from spill_hls.sim import SpillConfig
from spill_hls.sim.sets import TRAINING_CAPACITY, TRAINING_START


def action_bound(config: SpillConfig, clip: float | None) -> float:
    """The action limit: the env's clip, else the model's, else the 80 A rail."""
    bound = clip if clip is not None else config.clip
    return float(RAIL_AMPS if bound is None else bound)


def draw_spill(rng: np.random.Generator) -> int:
    return int(rng.integers(TRAINING_START, TRAINING_START + TRAINING_CAPACITY))


class SpillEnv(gym.Env):
    """One spill of the spill model, stepped at the 10 kHz control rate."""

    metadata = {"render_modes": []}

    def __init__(
        self, config: SpillConfig | None = None, clip: float | None = None, history: int = 1
    ) -> None:
        self.config = config or SpillConfig()
        self.bound = action_bound(self.config, clip)
        self._episodes = SpillEpisodes(self.config, history)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(history,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-self.bound, self.bound, shape=(1,), dtype=np.float32)
        self.spill: int | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.spill = int(seed) if seed is not None else draw_spill(self.np_random)
        obs = self._episodes.start([self.spill])
        return obs[0], {"spill": self.spill}

    def step(self, action):
        if self.spill is None or self._episodes.done:
            raise RuntimeError("call reset() before step(), and again after the spill ends")
        a = np.clip(finite_actions(action, 1), -self.bound, self.bound)
        obs, s = self._episodes.advance(a)
        terminated = self._episodes.done
        info: dict[str, Any] = {"spill": self.spill, "intensity": float(s[0])}
        if terminated:
            info["sdf"] = float(self._episodes.sdf()[0])
        return obs[0], float(-abs(s[0] - 1.0)), terminated, False, info
