"""Gymnasium environments over the spill model; `import spill_hls` registers `spill_hls/Spill-v0`."""

from spill_hls.envs.spill_env import SpillEnv
from spill_hls.envs.vector_env import SpillVectorEnv
from spill_hls.registration import ENV_ID, register

__all__ = ["ENV_ID", "SpillEnv", "SpillVectorEnv", "register"]
