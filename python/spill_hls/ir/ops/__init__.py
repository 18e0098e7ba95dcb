"""The ops of the IR, one module each; OPS maps the `op` field of ir.json to its class."""

from spill_hls.ir.ops.base import Op
from spill_hls.ir.ops.clip import Clip
from spill_hls.ir.ops.conv1d_stream import Conv1DStream
from spill_hls.ir.ops.dense import Dense
from spill_hls.ir.ops.gru import GRU
from spill_hls.ir.ops.pid import PID

Layer = Dense | GRU | Conv1DStream | PID | Clip
OPS: dict[str, type[Op]] = {cls.OP: cls for cls in (Dense, GRU, Conv1DStream, PID, Clip)}

__all__ = ["GRU", "OPS", "PID", "Clip", "Conv1DStream", "Dense", "Layer", "Op"]
