"""Write a project folder: rendered sources, the self-contained ap_types headers, test vectors, ir.json,
and a copy of the source model."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

from spill_hls.artifact import resolve_model_path
from spill_hls.controllers import TorchController
from spill_hls.errors import SpillHlsError
from spill_hls.hls.backends import backend_unit
from spill_hls.hls.destination import check_destination, staged_project
from spill_hls.hls.paths import include_dir
from spill_hls.hls.render import render_project, write_rendered
from spill_hls.hls.vectors import Vectors, make_vectors
from spill_hls.ir import IR

#: The copy of the source model kept in every project (verified against ir.json's sha256).
MODEL_FILE = "model.pt"


def _write_vectors(v: Vectors, root: Path) -> None:
    d = root / "tb_data"
    d.mkdir(exist_ok=True)
    with open(d / "inputs.txt", "w") as f:
        f.write(
            f"# spill-hls testbench input: {v.intensity.shape[0]} spills x {v.intensity.shape[1]} ticks, "
            "one spill per line, normalised intensity samples s\n"
            f"# open-loop spills (spill_hls.sim, zero action), evaluation seeds {v.seeds[0]}..{v.seeds[-1]}\n"
        )
        for row in v.intensity:
            f.write(" ".join(repr(float(x)) for x in row) + "\n")
    with open(d / "expected.txt", "w") as f:
        f.write("# spill-hls expected actions of the float model, one line per tick, spill after spill\n")
        f.write("# kind float\n")
        f.write(f"# tolerance {v.tolerance!r}\n")
        f.write(f"# bound {v.bound_kind}\n")
        for x in v.expected.reshape(-1):
            f.write(repr(float(x)) + "\n")


def _source_bytes(ir: IR) -> bytes | None:
    """The source model's bytes, read before anything is written, checked against ir.json's hash."""
    if not ir.source.get("model"):
        return None
    data = resolve_model_path(ir.source["model"]).read_bytes()
    if ir.source.get("sha256") and hashlib.sha256(data).hexdigest() != ir.source["sha256"]:
        raise SpillHlsError(f"{ir.source['model']} changed while it was being converted; convert it again")
    return data


def write_project(ir: IR, controller: TorchController, out: str | Path, force: bool = False) -> Path:
    """Render everything into `out` and return it.

    The project is written beside `out` and swapped in whole (hls/destination.py): `out`
    holds the old project or the new one, never a mix, whatever happens meanwhile.
    """
    root = Path(out)
    check_destination(root, force)
    vectors = make_vectors(controller, ir)
    files = render_project(
        ir,
        {
            "spills": vectors.intensity.shape[0],
            "steps": vectors.intensity.shape[1],
            "tolerance": vectors.tolerance,
            "bound_kind": vectors.bound_kind,
            "loop": vectors.loop,
            "seeds": f"{vectors.seeds[0]}..{vectors.seeds[-1]}",
        },
    )
    model = _source_bytes(ir)
    with staged_project(root) as stage:
        write_rendered(files, stage)
        inc = include_dir()
        backend = backend_unit(ir.target.backend)
        for sub in backend.includes:
            shutil.copytree(inc / sub, stage / "include" / sub)
        if backend.generate is not None:
            backend.generate(ir, stage)
        _write_vectors(vectors, stage)
        if model is not None:
            # The float reference travels with the project, so `verify` needs only the folder.
            (stage / MODEL_FILE).write_bytes(model)
        (stage / "ir.json").write_text(ir.to_json() + "\n", encoding="utf-8")
    return root
