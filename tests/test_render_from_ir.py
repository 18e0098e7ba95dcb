"""The backend renders a project from its ir.json and its test vectors alone: the float model is
run once, at conversion (convert/vectors.py), and the HLS side imports no torch."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from spill_hls.convert.frontend import build_ir, load_for_convert
from spill_hls.convert.precision import HLSConfig, apply_overrides
from spill_hls.convert.vectors import make_vectors
from spill_hls.errors import SpillHlsError
from spill_hls.hls.project import write_project
from spill_hls.hls.vectors import Vectors
from spill_hls.targets.parts import checked_part_name

#: Run with torch unimportable: load the IR and the vectors, write the project, say what was loaded.
RENDER = """
import sys
sys.modules["torch"] = None  # any import of torch now fails
from spill_hls.hls.project import write_project
from spill_hls.hls.vectors import Vectors
from spill_hls.ir import load_ir
ir_json, vectors_json, out = sys.argv[1:]
write_project(load_ir(ir_json), Vectors.from_json(open(vectors_json).read()), out)
print(sorted(m for m in sys.modules if m.startswith(("spill_hls.controllers", "spill_hls.convert"))))
"""


def _files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize(("model", "backend"), [("builtin:tcn16", "vitis"), ("builtin:observer", "oneapi")])
def test_a_project_renders_again_from_ir_json_and_vectors(tmp_path: Path, model: str, backend: str) -> None:
    cfg = apply_overrides(HLSConfig(), backend=backend)
    cfg.part = checked_part_name(cfg.part_name)
    controller, source, name = load_for_convert(model)
    ir = build_ir(controller, cfg, name, source)
    vectors = make_vectors(controller, ir)
    write_project(ir, vectors, tmp_path / "a")
    (tmp_path / "vectors.json").write_text(vectors.to_json())
    run = subprocess.run(
        [
            sys.executable,
            "-c",
            RENDER,
            str(tmp_path / "a" / "ir.json"),
            str(tmp_path / "vectors.json"),
            str(tmp_path / "b"),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"  # neither the controllers nor the converter was imported
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert sorted(a) == sorted(b) and all(a[f] == b[f] for f in a)


def test_vectors_read_back_exactly_and_refuse_other_files() -> None:
    import numpy as np

    v = Vectors(np.array([[0.1, 1 / 3]]), np.array([[-2e-17, 5.0]]), 1e-3, "worst-case", [7], "closed-loop")
    back = Vectors.from_json(v.to_json())
    assert (
        back.intensity.tobytes() == v.intensity.tobytes() and back.expected.tobytes() == v.expected.tobytes()
    )
    assert (back.tolerance, back.bound_kind, back.seeds, back.loop) == (
        1e-3,
        "worst-case",
        [7],
        "closed-loop",
    )
    with pytest.raises(SpillHlsError, match="vectors: not a spill-hls vectors file"):
        Vectors.from_json('{"format": "something else"}')
