"""`verify --constants FILE --plant SPEC`: the design reloaded with a machine's run-time constants,
in the closed loop on that machine, against the float observer built for it (the same rebuild as
`spill-hls constants`), so that a reload is checked as a conversion is.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spill_hls.controllers import TorchController
from spill_hls.controllers.base import spill_config_of
from spill_hls.controllers.observer import lift_strict
from spill_hls.convert.reload import rebuilt_for, reloaded_ir
from spill_hls.hls.constants import block_words, observer_op, read_constants
from spill_hls.ir import IR
from spill_hls.sim import SpillConfig
from spill_hls.sim.plant import parse_plant, plant_label


def reloaded_design(
    ir: IR, controller: TorchController, constants: str | Path, plant: str | None
) -> tuple[IR, TorchController, SpillConfig, list[str]]:
    """The design with the file's constants, the float reference and the machine of the loop, and
    the notes saying which (and whether the file holds the constants of that machine's observer)."""
    base = spill_config_of(controller)
    cfg = parse_plant(plant, base)
    design = read_constants(constants, ir)
    expected = block_words(observer_op(reloaded_ir(controller, cfg, ir)))
    differ = int(np.count_nonzero(block_words(observer_op(design)) != expected))
    notes = [
        f"constants: {constants} (latency {observer_op(design).latency}); machine: {plant_label(cfg, base)}",
        "the constants are those of the observer rebuilt for the machine"
        if differ == 0
        else f"the constants differ from the observer rebuilt for the machine in {differ} words",
    ]
    # the rebuilt observer keeps the ripple law its constants were tuned on (observer_machine), so
    # the loop's machine differs from its own in that law on purpose
    return design, lift_strict(rebuilt_for(controller, cfg)), cfg, notes
