"""Write a project folder: rendered sources, the self-contained ap_types headers, test vectors, ir.json,
and a copy of the source model."""

from __future__ import annotations

import shutil
from pathlib import Path

from spill_hls.artifact import resolve_model_path
from spill_hls.controllers import TorchController
from spill_hls.convert.ir import IR
from spill_hls.convert.paths import include_dir
from spill_hls.convert.render import render_project, write_rendered
from spill_hls.convert.vectors import Vectors, make_vectors
from spill_hls.errors import SpillHlsError

#: The copy of the source model kept in every project (verified against ir.json's sha256).
MODEL_FILE = "model.pt"


def prepare_dir(out: Path, force: bool) -> None:
    """Refuse a non-empty folder (or a file) unless `force`; with force, empty the folder."""
    if out.exists() and not out.is_dir():
        raise SpillHlsError(f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise SpillHlsError(f"{out} exists and is not empty; pass --force to replace its contents")
        for child in out.iterdir():
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child)
            else:
                child.unlink()
    out.mkdir(parents=True, exist_ok=True)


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


def write_project(ir: IR, controller: TorchController, out: str | Path, force: bool = False) -> Path:
    """Render everything into `out` and return it."""
    root = Path(out)
    vectors = make_vectors(controller, ir)  # before touching the folder: a failure leaves it as it was
    files = render_project(
        ir,
        {
            "spills": vectors.intensity.shape[0],
            "steps": vectors.intensity.shape[1],
            "tolerance": vectors.tolerance,
            "bound_kind": vectors.bound_kind,
            "seeds": f"{vectors.seeds[0]}..{vectors.seeds[-1]}",
        },
    )
    prepare_dir(root, force)
    write_rendered(files, root)
    inc = include_dir()
    for sub in ("fixed", "ap_types"):
        shutil.copytree(inc / sub, root / "include" / sub)
    _write_vectors(vectors, root)
    if ir.source.get("model"):
        # The float reference travels with the project, so `verify` needs only the folder.
        shutil.copyfile(resolve_model_path(ir.source["model"]), root / MODEL_FILE)
    (root / "ir.json").write_text(ir.to_json() + "\n")
    return root
