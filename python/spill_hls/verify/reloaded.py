"""`verify --constants FILE --plant SPEC [--machine SPEC]`: the design reloaded with a machine's
run-time constants, in the closed loop on the plant, against the float observer built for the
machine the constants were written for (the same rebuild as `spill-hls constants`; by default the
plant), so that a reload is checked as a conversion is. The plant may differ from that machine
(constants identified from logged spills, run on the true machine): the SDF loss then is still the
fixed point's, not the identification's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spill_hls.controllers import TorchController
from spill_hls.controllers.base import spill_config_of
from spill_hls.controllers.observer import lift_strict
from spill_hls.convert.reload import rebuilt_for, reloaded_ir
from spill_hls.errors import SpillHlsError
from spill_hls.hls.constants import block_words, observer_op, read_constants
from spill_hls.ir import IR
from spill_hls.sim import SpillConfig
from spill_hls.sim.plant import parse_plant, plant_label


def reloaded_design(
    ir: IR,
    controller: TorchController,
    constants: str | Path,
    plant: str | None,
    machine: str | None = None,
) -> tuple[IR, TorchController, SpillConfig, list[str]]:
    """The design with the file's constants, the float reference (the observer rebuilt for
    `machine`, default the plant) and the loop's machine (`plant`), and the notes saying which. A
    file that does not hold the constants of the reference's observer is refused in one line: the
    SDF loss would measure the difference of two machines, not the fixed point."""
    base = spill_config_of(controller)
    cfg = parse_plant(plant, base)
    built = cfg if machine is None else parse_plant(machine, base)
    design = read_constants(constants, ir)
    expected = block_words(observer_op(reloaded_ir(controller, built, ir)))
    differ = int(np.count_nonzero(block_words(observer_op(design)) != expected))
    which = "--machine" if machine is not None else "--plant"
    if differ:
        raise SpillHlsError(
            f"{constants}: {differ} words differ from the observer rebuilt for the {which} machine "
            f"({plant_label(built, base)}); give the machine they were written for with --machine"
        )
    notes = [
        f"constants: {constants} (latency {observer_op(design).latency}), those of the observer "
        f"rebuilt for {plant_label(built, base)}; loop machine: {plant_label(cfg, base)}",
    ]
    # the rebuilt observer keeps the ripple law its constants were tuned on (observer_machine), so
    # the loop's machine differs from its own in that law on purpose
    return design, lift_strict(rebuilt_for(controller, built)), cfg, notes
