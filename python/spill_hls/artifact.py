"""model.pt: one versioned file for every controller, written by torch.save, read with weights_only.

Layout (a plain dict, so `torch.load(..., weights_only=True)` can read it and nothing can run):
format, format_version, kind, hyperparameters, clip, state_dict, provenance.
`builtin:NAME` names a model shipped in spill_hls/models/NAME.pt.
"""

from __future__ import annotations

import datetime as _dt
import os
import pickle
import tempfile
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
    """Write `controller` with its provenance; refuses to overwrite unless `force`.

    The file is written next to its destination and renamed into place, so an interrupted
    save never leaves a half-written model behind.
    """
    path = Path(path)
    if path.exists() and not force:
        raise SpillHlsError(f"{path} exists; pass --force to overwrite it")
    if path.exists() and not path.is_file():
        raise SpillHlsError(f"{path} exists and is not a file")
    state = controller.state_dict()
    if controller.kind == "pid" and any(v.numel() != 1 for v in state.values()):
        raise ValueError("only a single PID (scalar gains) can be saved, not a batch of gains")
    prov = {"date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "spill_hls_version": __version__}
    prov.update(provenance or {})
    payload = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "kind": controller.kind,
        "hyperparameters": controller.hyperparameters(),
        "clip": controller.clip,
        "state_dict": {k: v.detach().to("cpu", torch.float32).clone() for k, v in state.items()},
        "provenance": prov,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        torch.save(payload, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def read_artifact(spec: str | Path) -> dict[str, Any]:
    """The validated payload of a model file; one clear error for anything else."""
    path = resolve_model_path(spec)
    if not zipfile.is_zipfile(path):
        raise SpillHlsError(
            f"{path}: not a model file (corrupt or truncated, or not written by torch.save)"
        )
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        text = str(exc)
        if "global" in text.lower():  # a GLOBAL outside the allow-list: code, not data
            raise SpillHlsError(
                f"{path}: refused, it holds objects that would run code when loaded "
                "(spill-hls reads model files with weights_only=True)"
            ) from None
        raise SpillHlsError(f"{path}: not a readable model file (corrupt pickle)") from None
    except Exception as exc:  # noqa: BLE001 - any failure to parse a user's file is the user's error
        raise SpillHlsError(f"{path}: not a readable model file ({type(exc).__name__})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise SpillHlsError(f"{path}: not a spill-hls model (no '{FORMAT}' header)")
    version = payload.get("format_version")
    if version != FORMAT_VERSION:
        raise SpillHlsError(
            f"{path}: model format version {version!r}, this spill-hls reads {FORMAT_VERSION}"
        )
    kind = payload.get("kind")
    if kind not in KINDS:
        raise SpillHlsError(f"{path}: unknown controller kind {kind!r} (known: {', '.join(KINDS)})")
    for key in ("hyperparameters", "state_dict", "provenance"):
        if not isinstance(payload.get(key), dict):
            raise SpillHlsError(f"{path}: model file lacks a valid '{key}' entry")
    if not all(isinstance(v, torch.Tensor) for v in payload["state_dict"].values()):
        raise SpillHlsError(f"{path}: model file's state_dict holds something other than tensors")
    clip = payload.get("clip")
    if clip is not None and not isinstance(clip, (int, float)):
        raise SpillHlsError(f"{path}: model file's clip is not a number")
    return payload


def controller_from_artifact(payload: dict[str, Any]) -> TorchController:
    """Rebuild the controller a validated payload describes."""
    cls = KINDS[payload["kind"]]
    try:
        controller = cls(clip=payload.get("clip"), **payload["hyperparameters"])
        controller.load_state_dict(payload["state_dict"])
    except (TypeError, ValueError, RuntimeError) as exc:
        msg = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else type(exc).__name__
        raise SpillHlsError(
            f"model does not match its declared {payload['kind']} architecture: {msg}"
        ) from None
    return controller.eval()


def load_model(spec: str | Path) -> TorchController:
    """Load a controller from a model file or `builtin:NAME`."""
    return controller_from_artifact(read_artifact(spec))


def load_model_with_payload(spec: str | Path) -> tuple[TorchController, dict[str, Any]]:
    """The controller and its payload (provenance, hyperparameters) from one read of the file."""
    payload = read_artifact(spec)
    return controller_from_artifact(payload), payload
