"""Where a model file is: a path, or `builtin:NAME` for a model shipped in spill_hls/models/NAME.pt.

Kept apart from artifact.py (which reads the file with torch) so that what only needs the file's
place or bytes, such as a project written from an ir.json, imports no torch.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from spill_hls.errors import SpillHlsError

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
