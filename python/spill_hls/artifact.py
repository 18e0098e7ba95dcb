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
from pathlib import Path
from typing import Any

import torch

from spill_hls import __version__
from spill_hls.controllers import KINDS, TorchController
from spill_hls.errors import SpillHlsError
from spill_hls.inputs import open_bounded
from spill_hls.model_files import BUILTIN_PREFIX as BUILTIN_PREFIX
from spill_hls.model_files import MAX_MEMBERS as MAX_MEMBERS
from spill_hls.model_files import MAX_MODEL_BYTES as MAX_MODEL_BYTES
from spill_hls.model_files import MAX_MODEL_FILE_BYTES as MAX_MODEL_FILE_BYTES
from spill_hls.model_files import MAX_PICKLE_BYTES as MAX_PICKLE_BYTES
from spill_hls.model_files import builtin_dir as builtin_dir
from spill_hls.model_files import builtin_models as builtin_models
from spill_hls.model_files import model_bytes as model_bytes
from spill_hls.model_files import model_sha256 as model_sha256
from spill_hls.model_files import resolve_model_path

FORMAT = "spill-hls-model"
FORMAT_VERSION = 1
#: The way from a network of one's own to a model file (README, "Bring your own model").
IMPORT_HINT = (
    "your own network: `spill-hls import torch FILE --inputs error[,prev_action] -o model.pt` "
    "(a torch.export or TorchScript file) or spill_hls.from_torch(module, inputs=...)"
)


def save_model(
    path: str | Path,
    controller: TorchController,
    provenance: dict[str, Any] | None = None,
    *,
    force: bool = False,
    beside: bool = False,
) -> Path:
    """Write `controller` with its provenance; refuses to overwrite unless `force`. Returns the
    path written: with `beside`, a file that exists (another run's, written while this one
    trained) is kept and the model goes to the first free STEM.N.pt beside it (L13).

    The file is written next to its destination and renamed into place, so an interrupted
    save never leaves a half-written model behind; without `force` it is linked into place, so
    that two saves racing to one name never overwrite each other.
    """
    path = Path(path)
    if path.exists() and not force and beside and not path.is_symlink():
        path = _free_beside(path)
    if path.exists() and not force:
        raise SpillHlsError(f"{path} exists; pass --force to overwrite it")
    if path.exists() and not path.is_file():
        raise SpillHlsError(f"{path} exists and is not a file")
    state = controller.state_dict()
    if controller.kind == "pid" and any(v.numel() != 1 for v in state.values()):
        raise ValueError("only a single PID (scalar gains) can be saved, not a batch of gains")
    prov = {
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "spill_hls_version": __version__,
    }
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
        if force:
            os.replace(tmp, path)
        else:
            while True:
                try:
                    os.link(tmp, path)  # fails where a file appeared since the check: never replaced
                    break
                except FileExistsError:
                    if not beside:
                        raise SpillHlsError(f"{path} exists; pass --force to overwrite it") from None
                    path = _free_beside(path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _free_beside(path: Path) -> Path:
    """The first STEM.N.SUFFIX (N = 1, 2, ...) beside `path` that does not exist."""
    n = 1
    while (other := path.with_name(f"{path.stem}.{n}{path.suffix}")).exists() or other.is_symlink():
        n += 1
    return other


def _check_zip(path: Path) -> None:
    """Refuse a zip torch.load could not read within bounded memory: compressed members (torch.save
    stores them; deflate lets a small file expand a thousandfold), or members, a pickle or a total
    beyond the bounds above. The file itself is a regular file within MAX_MODEL_FILE_BYTES."""
    with open_bounded(path, MAX_MODEL_FILE_BYTES, "a model file"):
        pass
    if not zipfile.is_zipfile(path):
        raise SpillHlsError(f"{path}: not a model file (corrupt or truncated, or not written by torch.save)")
    try:
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
    except (zipfile.BadZipFile, OSError, ValueError, NotImplementedError):
        raise SpillHlsError(f"{path}: not a model file (unreadable zip directory)") from None
    if len(infos) > MAX_MEMBERS:
        raise SpillHlsError(f"{path}: not a model file ({len(infos)} zip members)")
    names = [i.filename for i in infos]
    for marker, what in (
        ("/code/__torch__/", "a TorchScript module"),
        ("/models/model.json", "a torch.export program"),
    ):
        if any(marker in n for n in names):
            raise SpillHlsError(f"{path}: {what}, not a spill-hls model; {IMPORT_HINT}")
    if any(i.compress_type != zipfile.ZIP_STORED for i in infos):
        raise SpillHlsError(f"{path}: not a model file (compressed zip members; torch.save stores them)")
    total = sum(i.file_size for i in infos)
    if total > MAX_MODEL_BYTES:
        raise SpillHlsError(
            f"{path}: {total / 2**20:.0f} MiB of data, more than a model holds "
            f"(at most {MAX_MODEL_BYTES >> 20} MiB)"
        )
    if any(i.filename.endswith("data.pkl") and i.file_size > MAX_PICKLE_BYTES for i in infos):
        raise SpillHlsError(
            f"{path}: its pickle is larger than {MAX_PICKLE_BYTES >> 20} MiB; not a model file"
        )


#: The most elements a model's tensors hold together (MAX_MODEL_BYTES of float32).
MAX_ELEMENTS = MAX_MODEL_BYTES // 4


def _check_tensors(path: Path, state: dict[str, Any]) -> None:
    """Real, finite floating-point (or integer) tensors only: complex weights would lose their
    imaginary part, NaN or inf weights make every result NaN. Sizes are bounded before any value
    is touched: a view with stride 0 stores one number yet claims billions of elements (M4), and a
    tensor on the meta device has no values at all (L3)."""
    total = 0
    for k, v in state.items():
        if not isinstance(v, torch.Tensor):
            raise SpillHlsError(f"{path}: model file's state_dict holds something other than tensors")
        if v.is_complex() or v.dtype == torch.bool or v.layout != torch.strided:
            raise SpillHlsError(
                f"{path}: tensor {str(k)[:60]!r} is {v.dtype} ({v.layout}); a model holds real dense tensors"
            )
        if v.device.type != "cpu":
            raise SpillHlsError(
                f"{path}: tensor {str(k)[:60]!r} is on the {v.device.type} device; a model holds its values"
            )
        stored = v.untyped_storage().nbytes() // max(v.element_size(), 1)
        if v.numel() > stored:
            raise SpillHlsError(
                f"{path}: tensor {str(k)[:60]!r} claims {v.numel()} elements over {stored} stored "
                "(an overlapping view); a model's tensors are plain"
            )
        total += v.numel()
        if total > MAX_ELEMENTS:
            raise SpillHlsError(f"{path}: its tensors hold more than {MAX_ELEMENTS} elements; not a model")
        if v.is_floating_point() and not bool(torch.isfinite(v).all()):
            raise SpillHlsError(f"{path}: tensor {str(k)[:60]!r} holds NaN or infinite values")


def read_artifact(spec: str | Path) -> dict[str, Any]:
    """The validated payload of a model file; one clear error for anything else."""
    path = resolve_model_path(spec)
    _check_zip(path)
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
        raise SpillHlsError(f"{path}: not a spill-hls model (no '{FORMAT}' header); {IMPORT_HINT}")
    version = payload.get("format_version")
    if type(version) is not int or version != FORMAT_VERSION:
        raise SpillHlsError(
            f"{path}: model format version {version!r}, this spill-hls reads {FORMAT_VERSION}"
        )
    kind = payload.get("kind")
    if not isinstance(kind, str) or kind not in KINDS:
        shown = repr(kind[:40]) if isinstance(kind, str) else f"a {type(kind).__name__}"
        raise SpillHlsError(f"{path}: unknown controller kind {shown} (known: {', '.join(KINDS)})")
    for key in ("hyperparameters", "state_dict", "provenance"):
        if not isinstance(payload.get(key), dict):
            raise SpillHlsError(f"{path}: model file lacks a valid '{key}' entry")
    _check_tensors(path, payload["state_dict"])
    clip = payload.get("clip")
    if clip is not None and (isinstance(clip, bool) or not isinstance(clip, (int, float))):
        raise SpillHlsError(f"{path}: model file's clip is not a number")
    return payload


def _first_informative_line(exc: BaseException) -> str:
    """The line of an error that says what is wrong: torch's load_state_dict opens with a header
    ("Error(s) in loading state_dict for X:") and names the key and shape on the next line."""
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    if lines[0].endswith(":") and len(lines) > 1:
        return f"{lines[0]} {lines[1]}"[:240]
    return lines[0][:240]


def controller_from_artifact(payload: dict[str, Any]) -> TorchController:
    """Rebuild the controller a validated payload describes."""
    cls = KINDS[payload["kind"]]
    try:
        controller = cls(clip=payload.get("clip"), **payload["hyperparameters"])
        controller.load_state_dict(payload["state_dict"])
    except (TypeError, ValueError, RuntimeError) as exc:
        msg = _first_informative_line(exc)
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
