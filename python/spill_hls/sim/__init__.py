"""The spill model (physics only): configuration, disturbances, the batched step, SDF, sets."""

from spill_hls.sim.config import SpillConfig
from spill_hls.sim.disturbance import SpillBatch
from spill_hls.sim.model import SpillModel, SpillState
from spill_hls.sim.sdf import sdf, summarize

__all__ = ["SpillBatch", "SpillConfig", "SpillModel", "SpillState", "sdf", "summarize"]
