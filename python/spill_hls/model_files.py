"""Where a model file is: a path, or `builtin:NAME` for a model shipped in spill_hls/models/NAME.pt.

Kept apart from artifact.py (which reads the file with torch) so that what only needs the file's
place or bytes, such as a project written from an ir.json, imports no torch.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from spill_hls.errors import SpillHlsError
from spill_hls.inputs import read_bounded, sha256_file

BUILTIN_PREFIX = "builtin:"


def builtin_dir() -> Path:
    return Path(str(resources.files("spill_hls") / "models"))


def builtin_models() -> dict[str, Path]:
    """Shipped models by name (`builtin:NAME`)."""
    return {p.stem: p for p in sorted(builtin_dir().glob("*.pt"))}


def resolve_model_path(spec: str | Path) -> Path:
    """A file path, or `builtin:NAME` for a shipped model; refuses what does not exist."""
    spec = str(spec)
    if spec.startswith(BUILTIN_PREFIX):
        name = spec[len(BUILTIN_PREFIX) :]
        models = builtin_models()
        if name not in models:
            known = ", ".join(models) or "none"
            raise SpillHlsError(f"no built-in model {name!r} (shipped: {known})")
        return models[name]
    path = Path(spec)
    if not path.is_file():
        raise SpillHlsError(f"model file not found: {spec}")
    return path


#: Bounds on a model file, checked on the zip's directory before torch.load reads anything: the
#: largest model spill-hls builds (a GRU of 1024 units) is about 40 MB of tensors.
MAX_MODEL_BYTES = 256 << 20
MAX_PICKLE_BYTES = 16 << 20
MAX_MEMBERS = 10_000
#: A model file: its members' data and the zip's headers (checked with stat, before any read).
MAX_MODEL_FILE_BYTES = MAX_MODEL_BYTES + MAX_PICKLE_BYTES


def model_bytes(path: str | Path) -> bytes:
    """The bytes of a model file, read within MAX_MODEL_FILE_BYTES (a 2 GB sparse file is one line)."""
    return read_bounded(path, MAX_MODEL_FILE_BYTES, "a model file")


def model_sha256(path: str | Path) -> str:
    """The SHA-256 of a model file, hashed in chunks within MAX_MODEL_FILE_BYTES (M6)."""
    return sha256_file(path, MAX_MODEL_FILE_BYTES, "a model file")
