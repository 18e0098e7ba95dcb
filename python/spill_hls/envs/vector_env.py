"""A Gymnasium VectorEnv over the batched spill model: N spills advance in one model call.

Every spill lasts 430 steps, so all sub-environments end together; with next-step autoreset
the call after the end starts N new training spills (reward 0, not terminated).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from spill_hls.envs.episodes import SpillEpisodes, finite_actions
from spill_hls.envs.spill_env import action_bound, draw_spill
from spill_hls.sim import SpillConfig


class SpillVectorEnv(VectorEnv):
    """`num_envs` spills stepped together by the batched model (not a loop over single envs)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 8,
        config: SpillConfig | None = None,
        clip: float | None = None,
        history: int = 1,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.num_envs = num_envs
        self.config = config or SpillConfig()
        self.bound = action_bound(self.config, clip)
        self._episodes = SpillEpisodes(self.config, history)
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(history,), dtype=np.float32)
        self.single_action_space = gym.spaces.Box(-self.bound, self.bound, shape=(1,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.spills: list[int] = []
        self._needs_reset = True

    def _start(self) -> np.ndarray:
        self.spills = [draw_spill(self.np_random) for _ in range(self.num_envs)]
        self._needs_reset = False
        return self._episodes.start(self.spills)

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        """Seed the generator (an int) or pick the spills outright (a list of N seeds)."""
        if isinstance(seed, (list, tuple)):
            if len(seed) != self.num_envs:
                raise ValueError(f"reset needs {self.num_envs} spill seeds, got {len(seed)}")
            super().reset(seed=int(seed[0]))
            self.spills, self._needs_reset = [int(s) for s in seed], False
            obs = self._episodes.start(self.spills)
        else:
            super().reset(seed=seed)
            obs = self._start()
        return obs, {"spill": np.asarray(self.spills)}

    def step(self, actions):
        n = self.num_envs
        if self._needs_reset:
            obs = self._start()
            zeros = np.zeros(n, dtype=bool)
            return obs, np.zeros(n), zeros, zeros.copy(), {"spill": np.asarray(self.spills)}
        a = np.clip(finite_actions(actions, n), -self.bound, self.bound)
        obs, s = self._episodes.advance(a)
        done = self._episodes.done
        info: dict[str, Any] = {"spill": np.asarray(self.spills), "intensity": s}
        if done:
            info["sdf"] = self._episodes.sdf()
            self._needs_reset = True
        terminated = np.full(n, done)
        return obs, -np.abs(s - 1.0), terminated, np.zeros(n, dtype=bool), info
