"""An observer design's constants for another machine: the model's observer rebuilt for that
machine's SpillConfig with the model's tuned parameters (no search), laid out in the design's
sizes, refused in one line where the machine does not fit them (hls/constants.py writes the file).
"""

from __future__ import annotations

import copy
from typing import Any

from spill_hls.controllers import TorchController
from spill_hls.controllers.observer import HarmonicObserver, observer_machine
from spill_hls.controllers.residual import ObserverResidual
from spill_hls.convert.observer_values import observer_values
from spill_hls.errors import SpillHlsError
from spill_hls.hls.constants import observer_op, with_values
from spill_hls.ir import IR
from spill_hls.sim import SpillConfig


def observer_of(controller: TorchController) -> HarmonicObserver:
    """The harmonic observer of an observer model (itself, or the one under a residual GRU)."""
    if isinstance(controller, HarmonicObserver):
        return controller
    if isinstance(controller, ObserverResidual):
        return controller.observer
    raise SpillHlsError(f"a {controller.kind} model has no observer whose constants could be reloaded")


def rebuilt_for(controller: TorchController, cfg: SpillConfig) -> TorchController:
    """`controller` with its observer built for the machine `cfg` (with the ripple law its constants
    were tuned on, `observer_machine`): its params, the same clip (a residual GRU on top stays)."""
    obs = observer_of(controller)
    fresh = HarmonicObserver(config=observer_machine(cfg, obs.config), params=obs.params, clip=obs.clip)
    if isinstance(controller, HarmonicObserver):
        return fresh
    out = copy.deepcopy(controller)
    assert isinstance(out, ObserverResidual)
    out.observer = fresh
    return out


def design_values(observer: HarmonicObserver, ir: IR) -> dict[str, Any]:
    """`observer`'s constants in the sizes of the design `ir`; one line where they do not fit."""
    op = observer_op(ir)
    v = observer_values(observer, op.lines)
    for name, mine, design in (
        ("cycles", v["cycles"], op.cycles),
        ("substeps", v["substeps"], op.substeps),
        ("transit compartments", v["compartments"], op.compartments),
        ("mains hypotheses", v["hypotheses"], op.hypotheses),
    ):
        if mine != design:
            raise SpillHlsError(
                f"the machine's observer has {mine} {name}, the design {design}: convert the model for it"
            )
    if v["latency"] > op.latency_max:
        raise SpillHlsError(
            f"the machine's latency {v['latency']} is above the design's --max-latency {op.latency_max}"
        )
    return v


def reloaded_ir(controller: TorchController, cfg: SpillConfig, ir: IR) -> IR:
    """The design `ir` carrying the constants of `controller`'s observer rebuilt for `cfg`."""
    if controller.kind != ir.kind:
        raise SpillHlsError(f"a {controller.kind} model for a {ir.kind} design: convert the model instead")
    return with_values(ir, design_values(observer_of(rebuilt_for(controller, cfg)), ir))
