"""model.pt: one versioned file for every controller, written by torch.save, read with weights_only.

Layout (a plain dict, so `torch.load(..., weights_only=True)` can read it and nothing can run):
format, format_version, kind, hyperparameters, clip, state_dict, provenance.
`builtin:NAME` names a model shipped in spill_hls/models/NAME.pt.
"""

from __future__ import annotations

import datetime as _dt
import pickle
import zipfile
from importlib import resources
from pathlib import Path
from typing import Any

import torch

from spill_hls import __version__
from spill_hls.controllers import KINDS, TorchController
from spill_hls.errors import SpillHlsError

FORMAT = "spill-hls-model"
FORMAT_VERSION = 1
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
        name = spec[len(BUILTIN_PREFIX):]
        models = builtin_models()
        if name not in models:
            known = ", ".join(models) or "none"
            raise SpillHlsError(f"no built-in model {name!r} (shipped: {known})")
        return models[name]
    path = Path(spec)
    if not path.is_file():
        raise SpillHlsError(f"model file not found: {spec}")
    return path


def save_model(
    path: str | Path,
    controller: TorchController,
    provenance: dict[str, Any] | None = None,
    *,
    force: bool = False,
) -> Path:
    """Write `controller` with its provenance; refuses to overwrite unless `force`."""
    path = Path(path)
    if path.exists() and not force:
        raise SpillHlsError(f"{path} exists; pass --force to overwrite it")
    prov = {"date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "spill_hls_version": __version__}
    prov.update(provenance or {})
    payload = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "kind": controller.kind,
        "hyperparameters": controller.hyperparameters(),
        "clip": controller.clip,
        "state_dict": {k: v.detach().cpu().clone() for k, v in controller.state_dict().items()},
        "provenance": prov,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(payload, path)
    return path


def read_artifact(spec: str | Path) -> dict[str, Any]:
    """The validated payload of a model file; one clear error for anything else."""
    path = resolve_model_path(spec)
    if not zipfile.is_zipfile(path):
        raise SpillHlsError(f"{path}: not a model file (torch.save writes a zip archive; this is not one)")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        raise SpillHlsError(
            f"{path}: refused, it holds objects that would run code when loaded "
            "(spill-hls reads model files with weights_only=True)"
        ) from None
    except (RuntimeError, EOFError, zipfile.BadZipFile, OSError, ValueError) as exc:
        raise SpillHlsError(f"{path}: not a readable model file ({type(exc).__name__})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise SpillHlsError(f"{path}: not a spill-hls model (no '{FORMAT}' header)")
    version = payload.get("format_version")
    if version != FORMAT_VERSION:
        raise SpillHlsError(f"{path}: model format version {version!r}, this spill-hls reads {FORMAT_VERSION}")
    kind = payload.get("kind")
    if kind not in KINDS:
        raise SpillHlsError(f"{path}: unknown controller kind {kind!r} (known: {', '.join(KINDS)})")
    for key in ("hyperparameters", "state_dict", "provenance"):
        if not isinstance(payload.get(key), dict):
            raise SpillHlsError(f"{path}: model file lacks a valid '{key}' entry")
    return payload


def controller_from_artifact(payload: dict[str, Any]) -> TorchController:
    """Rebuild the controller a validated payload describes."""
    cls = KINDS[payload["kind"]]
    try:
        controller = cls(clip=payload.get("clip"), **payload["hyperparameters"])
        controller.load_state_dict(payload["state_dict"])
    except (TypeError, ValueError, RuntimeError) as exc:
        msg = str(exc).splitlines()[0][:160]
        raise SpillHlsError(f"model does not match its declared {payload['kind']} architecture: {msg}") from None
    return controller.eval()


def load_model(spec: str | Path) -> TorchController:
    """Load a controller from a model file or `builtin:NAME`."""
    return controller_from_artifact(read_artifact(spec))
