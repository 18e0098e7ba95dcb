"""ir.json against its model: convert the float model again with the configuration ir.json records
and refuse, in one line naming the first difference, a design that is not that conversion (every
constant, precision, table, reuse factor and the target), so that `verify` certifies the step
from model.pt to the design and not only the design; and the project's files that carry what the
csim cannot see (part, clock, reuse factors) against their rendering from that IR.
"""

from __future__ import annotations

import json
import reprlib
from pathlib import Path
from typing import Any

from spill_hls.controllers import TorchController
from spill_hls.errors import SpillHlsError
from spill_hls.ir import IR

#: Per backend, the project's files that tell the vendor tool the part, the clock and the reuse
#: factors: the csim's words do not depend on them, so they are compared with their rendering.
TARGET_FILES = {
    "vitis": ("build_prj.tcl", "firmware/parameters.h"),
    "oneapi": ("CMakeLists.txt", "firmware/parameters.h"),
    "rtl": (),  # its hardware is checked by simulation (backends/rtl/simulate.py)
}

#: What of ir.json's `source` a conversion determines (the rest, such as the model's path, its
#: hash and provenance, describes where it came from).
SOURCE_KEYS = ("kind", "hyperparameters", "clip", "config", "reuse")

_SHOWN = reprlib.Repr()
_SHOWN.maxstring = _SHOWN.maxother = 40
_SHOWN.maxlist = _SHOWN.maxdict = 4


def first_difference(a: Any, b: Any, where: str = "") -> tuple[str, Any, Any] | None:
    """(path, a's value, b's value) of the first place two JSON values differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in [*a, *(k for k in b if k not in a)]:
            if k not in a or k not in b:
                return f"{where}.{k}".lstrip("."), a.get(k, "(missing)"), b.get(k, "(missing)")
            d = first_difference(a[k], b[k], f"{where}.{k}")
            if d is not None:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            d = first_difference(x, y, f"{where}[{i}]")
            if d is not None:
                return d
        if len(a) != len(b):
            return f"{where} (length)".lstrip("."), len(a), len(b)
        return None
    same = type(a) is type(b) or (_number(a) and _number(b))  # 2 and 2.0 are one JSON number
    return None if same and a == b else (where.lstrip("."), a, b)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _comparable(ir: IR) -> dict[str, Any]:
    """The parts of an IR a conversion determines, in their JSON form (canonical spellings)."""
    d = json.loads(ir.to_json())
    d.pop("name")
    source = d.pop("source")
    d["source"] = {k: source.get(k) for k in SOURCE_KEYS if k in source}
    return d


def check_conversion(ir: IR, controller: TorchController, source: dict[str, Any], project: Path) -> None:
    """Refuse `ir` unless it equals the conversion of `controller` (whose description as convert
    records it is `source`) under the configuration `ir` records."""
    from spill_hls.convert.api import check_target
    from spill_hls.convert.frontend import build_ir
    from spill_hls.convert.precision import config_from_record

    if "config" not in ir.source:
        raise SpillHlsError(
            f"{project}/ir.json records no conversion configuration (written by an older spill-hls); "
            "convert the model again"
        )
    cfg = config_from_record(ir.source["config"])
    check_target(cfg)
    fresh = build_ir(controller, cfg, ir.name, source)
    diff = first_difference(_comparable(ir), _comparable(fresh))
    if diff is not None:
        path, got, want = diff
        raise SpillHlsError(
            f"{project}/ir.json is not the conversion of its model: {path} is {_SHOWN.repr(got)}, "
            f"converting the model gives {_SHOWN.repr(want)} (an edit, or another spill-hls's "
            "conversion: convert the model again)"
        )


def check_target_files(ir: IR, project: Path) -> None:
    """Refuse a project whose TARGET_FILES are not what `ir` renders (edited, or rendered from
    another ir.json): the estimate and the synthesis would describe two designs."""
    from spill_hls.hls.render import render_project

    names = TARGET_FILES[ir.target.backend]
    for name, text in render_project(ir, only=names).items():
        path = project / name
        if path.is_symlink() or not path.is_file():
            raise SpillHlsError(f"{path}: missing or not a plain file; convert the model again")
        if path.read_bytes() != text.encode("utf-8"):
            raise SpillHlsError(
                f"{path} is not what ir.json renders (edited, or from another conversion); "
                "convert the model again"
            )
