"""The IR is a leaf of the package: importing it loads none of its consumers (the emulator's
Python side, the backends, the estimator, torch), and it keeps no list of controller kinds."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from spill_hls.convert.frontend import build_ir, load_for_convert
from spill_hls.convert.precision import HLSConfig
from spill_hls.errors import SpillHlsError
from spill_hls.ir import IR

#: What the IR must not load: torch, the compiled emulator (spill_hls._core holds it and the training
#: kernels; the IR's numbers come from spill_hls._fixed alone), the emulator's Python side
#: (spill_hls.ir.program was it, inside the IR), and the IR's other consumers.
CONSUMERS = (
    "torch",
    "jinja2",
    "spill_hls._core",
    "spill_hls._core.emulator",
    "spill_hls.emulator",
    "spill_hls.ir.program",
    "spill_hls.hls",
    "spill_hls.estimate",
    "spill_hls.convert",
)


def test_importing_the_ir_loads_none_of_its_consumers() -> None:
    code = f"import sys, spill_hls.ir; print([m for m in {CONSUMERS!r} if m in sys.modules])"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


@pytest.fixture(scope="module")
def pid_ir() -> dict:
    controller, source, name = load_for_convert("builtin:pid")
    cfg = HLSConfig()
    cfg.part = cfg.part_name
    return json.loads(build_ir(controller, cfg, name, source).to_json())


def test_a_new_controller_family_is_a_label_the_ir_does_not_list(pid_ir: dict) -> None:
    """The kind is printed, not dispatched on: a family the IR has never heard of loads."""
    assert IR.from_dict({**pid_ir, "kind": "lstm"}).kind == "lstm"


@pytest.mark.parametrize("kind", ["", "PID", "pid\n#include <evil>", "x" * 41])
def test_a_kind_that_is_not_a_short_lowercase_label_is_refused(pid_ir: dict, kind: str) -> None:
    with pytest.raises(SpillHlsError, match="kind"):
        IR.from_dict({**pid_ir, "kind": kind})
