"""Controllers: the interface the loop drives and the trainable PID, GRU, TCN, LRU and observer modules."""

from spill_hls.controllers.base import RAIL_AMPS, Controller, TorchController, limit_action
from spill_hls.controllers.graph import GraphController
from spill_hls.controllers.gru import GRUController
from spill_hls.controllers.lru import LRUController
from spill_hls.controllers.observer import HarmonicObserver, ObserverParams
from spill_hls.controllers.pid import PIDController
from spill_hls.controllers.residual import ObserverResidual
from spill_hls.controllers.tcn import TCNController

#: The controller kinds a model.pt may hold, by the `kind` it records.
KINDS: dict[str, type[TorchController]] = {
    "pid": PIDController,
    "gru": GRUController,
    "tcn": TCNController,
    "observer": HarmonicObserver,
    "observer-gru": ObserverResidual,
    "lru": LRUController,
    "graph": GraphController,
}

__all__ = [
    "KINDS",
    "RAIL_AMPS",
    "Controller",
    "GraphController",
    "GRUController",
    "HarmonicObserver",
    "LRUController",
    "ObserverParams",
    "ObserverResidual",
    "PIDController",
    "TCNController",
    "TorchController",
    "limit_action",
]
