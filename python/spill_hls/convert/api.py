"""One call from a model file to a project folder: load, configure, build the IR, write."""

from __future__ import annotations

from pathlib import Path

from spill_hls.artifact import resolve_model_path
from spill_hls.convert.frontend import build_ir, load_for_convert
from spill_hls.convert.precision import HLSConfig, load_config
from spill_hls.convert.rules import DEFAULT_PARTS
from spill_hls.convert.vectors import make_vectors
from spill_hls.errors import SpillHlsError
from spill_hls.hls.destination import check_destination
from spill_hls.hls.project import write_project
from spill_hls.hls.self_check import raw_words
from spill_hls.ir import IR
from spill_hls.ir.core import BACKENDS
from spill_hls.targets.parts import lookup_part

#: The example model `convert` names when none is given: the shipped Tiny GRU.
DEFAULT_MODEL = "builtin:gru16"


#: Beside a model file, the HLS config it converts with by default (NAME.hls.yaml next to NAME.pt):
#: for a network whose precision the converter's defaults do not cover (builtin:gru64's modes).
SIDECAR_SUFFIX = ".hls.yaml"


def model_hls_config(model: str | Path) -> Path | None:
    """The config shipped beside `model` (a model.pt or builtin:NAME), or None if it has none (or
    is not found: `convert` says that after checking the destination, as it always has)."""
    try:
        side = resolve_model_path(model).with_suffix(SIDECAR_SUFFIX)
    except SpillHlsError:
        return None
    return side if side.is_file() else None


def check_target(config: HLSConfig) -> None:
    """Refuse a part the estimator (and so `verify`) cannot describe, of another vendor than the
    backend, or whose name is not a plain part number (it is written into build_prj.tcl); set
    `config.part` to the part's checked name (what ir.json records)."""
    part = lookup_part(config.part_name)
    vendor = {"vitis": "xilinx", "oneapi": "intel", "rtl": "xilinx"}[config.backend]
    if part.family.vendor != vendor:
        raise SpillHlsError(
            f"part {config.part_name} is of the {part.family.name} family; --backend {config.backend} takes "
            f"{'an Intel' if vendor == 'intel' else 'an AMD/Xilinx'} part "
            f"(default {DEFAULT_PARTS[config.backend]})"
        )
    config.part = part.name  # the vendor's spelling, whatever the case given


def convert(model: str | Path, out: str | Path, config: HLSConfig | None = None, force: bool = False) -> IR:
    """Convert `model` (a model.pt or builtin:NAME) into the project folder `out`; returns its IR.

    Without `config`, the model's own (`model_hls_config`) if it ships one, else the defaults.
    """
    if config is None:
        side = model_hls_config(model)
        config = load_config(side) if side is not None else HLSConfig()
    if config.backend not in BACKENDS:  # the CLI checks it too; this is the Python API's line
        raise SpillHlsError(f"unknown backend {config.backend!r} (known: {', '.join(BACKENDS)})")
    check_destination(Path(out), force)  # before any work: the model is read, the project rendered after
    check_target(config)
    controller, source, name = load_for_convert(model)
    ir = build_ir(controller, config, name, source)
    vectors = make_vectors(controller, ir)
    vectors.expected_raw = raw_words(ir, vectors.intensity)  # the project's own bit-exact ctest
    write_project(ir, vectors, out, force=force)
    return ir
