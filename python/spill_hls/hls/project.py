"""Write a project folder: rendered sources, the self-contained ap_types headers, test vectors, ir.json,
and a copy of the source model."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

from spill_hls.errors import SpillHlsError
from spill_hls.hls.backends import backend_unit
from spill_hls.hls.destination import check_destination, staged_project
from spill_hls.hls.paths import include_dir
from spill_hls.hls.render import render_project, write_rendered
from spill_hls.hls.vectors import Vectors
from spill_hls.hls.vectors import write_tb_data as _write_vectors
from spill_hls.ir import IR
from spill_hls.model_files import model_bytes, resolve_model_path

#: The copy of the source model kept in every project (verified against ir.json's sha256).
MODEL_FILE = "model.pt"


def _source_bytes(ir: IR) -> bytes | None:
    """The source model's bytes, read before anything is written, checked against ir.json's hash."""
    if not ir.source.get("model"):
        return None
    data = model_bytes(resolve_model_path(ir.source["model"]))
    if ir.source.get("sha256") and hashlib.sha256(data).hexdigest() != ir.source["sha256"]:
        raise SpillHlsError(f"{ir.source['model']} changed while it was being converted; convert it again")
    return data


def write_project(ir: IR, vectors: Vectors, out: str | Path, force: bool = False) -> Path:
    """Render everything into `out` from `ir` and its test `vectors` (convert/vectors.py makes
    them), and return it: no model is run, so nothing here needs torch.

    The project is written beside `out` and swapped in whole (hls/destination.py): `out`
    holds the old project or the new one, never a mix, whatever happens meanwhile.
    """
    root = Path(out)
    check_destination(root, force)
    files = render_project(ir, vectors.template_context())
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
