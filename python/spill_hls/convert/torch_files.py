"""A user's model file -> a module from_torch can read: a torch.export program (.pt2) or TorchScript.

What the file is comes from its zip directory, before anything is loaded: torch.export's
archive (`models/model.json`), TorchScript (`code/__torch__/`), or a torch.save pickle. A state
dict has no architecture and a pickled module would run code when loaded, so both are refused
with the way forward. TorchScript is turned into an exported program by torch's own converter
(`torch._export.converter`), given an example input in each layout in turn.
"""

from __future__ import annotations

import logging
import warnings
import zipfile
from pathlib import Path
from typing import Any

import torch

from spill_hls.convert.torch_import import LAYOUTS, Inputs
from spill_hls.errors import SpillHlsError

#: The way forward from a file spill-hls cannot read as a network.
POINTER = (
    "load it into your nn.Module and call spill_hls.from_torch(module, inputs=...), or save the module "
    "with torch.export.save(torch.export.export(module, (x,)), 'model.pt2') and run "
    "`spill-hls import torch model.pt2 --inputs error[,prev_action][,history=N] -o model.pt`"
)


def file_kind(path: str | Path) -> str:
    """'export', 'torchscript', 'pickle' (torch.save: a state dict, a module or a spill-hls model)."""
    p = Path(path)
    if not p.is_file():
        raise SpillHlsError(f"model file not found: {path}")
    if not zipfile.is_zipfile(p):
        raise SpillHlsError(f"{path}: not a torch file (torch.export, TorchScript or torch.save write zips)")
    try:
        with zipfile.ZipFile(p) as z:
            names = z.namelist()
    except (zipfile.BadZipFile, OSError, ValueError):
        raise SpillHlsError(f"{path}: unreadable zip directory") from None
    if any(n.endswith("/models/model.json") or n.endswith("/archive_format") for n in names):
        return "export"
    if any("/code/__torch__/" in n for n in names):
        return "torchscript"
    if any(n.endswith("data.pkl") for n in names):
        return "pickle"
    raise SpillHlsError(f"{path}: a zip that is no torch file")


def load_module(path: str | Path, inputs: Inputs) -> tuple[Any, str]:
    """(a module for from_torch, what the file was) of a torch.export program or TorchScript file."""
    kind = file_kind(path)
    if kind == "export":
        try:
            return torch.export.load(str(path)).module(), "torch.export program"
        except Exception as exc:  # noqa: BLE001 - any failure to read a user's file is the user's error
            raise SpillHlsError(f"{path}: torch.export.load failed ({_first(exc)})") from None
    if kind == "torchscript":
        return _from_torchscript(path, inputs), "TorchScript module"
    _refuse_pickle(path)
    raise AssertionError("unreachable")


def _refuse_pickle(path: str | Path) -> None:
    """A torch.save file: say what it holds and the way forward (nothing in it is run)."""
    try:
        obj = torch.load(str(path), map_location="cpu", weights_only=True)
    except Exception:  # noqa: BLE001 - a GLOBAL outside the allow-list: a pickled module (code)
        raise SpillHlsError(
            f"{path}: a pickled module (torch.save(module)), which would run code when loaded; {POINTER}"
        ) from None
    if isinstance(obj, dict) and obj.get("format") == "spill-hls-model":
        raise SpillHlsError(
            f"{path} is already a spill-hls model; convert it with `spill-hls convert {path}`"
        )
    if isinstance(obj, dict) and obj and all(isinstance(v, torch.Tensor) for v in obj.values()):
        raise SpillHlsError(f"{path}: a state_dict ({len(obj)} tensors) holds no architecture; {POINTER}")
    raise SpillHlsError(f"{path}: a torch.save file of a {type(obj).__name__}, not a network; {POINTER}")


def _from_torchscript(path: str | Path, inputs: Inputs) -> Any:
    try:
        from torch._export.converter import TS2EPConverter
    except ImportError:
        raise SpillHlsError(f"{path}: this torch cannot convert TorchScript; {POINTER}") from None
    try:
        ts = torch.jit.load(str(path), map_location="cpu")
    except Exception as exc:  # noqa: BLE001
        raise SpillHlsError(f"{path}: torch.jit.load failed ({_first(exc)})") from None
    ts.eval()
    logging.getLogger("torch._export").setLevel(logging.ERROR)  # its shape-specialisation notes
    f = inputs.width
    for layout in ("bf",) if inputs.history > 1 else LAYOUTS:  # (the layouts from_torch tries)
        # the shape check_equal runs it at (3 spills x 24 ticks), should the export fix it
        x = {"btf": (3, 24, f), "bft": (3, f, 24), "tbf": (24, 3, f), "bf": (72, f)}[layout]
        example = torch.zeros(*x)
        try:
            with torch.no_grad():
                ts(example)
        except Exception:  # noqa: BLE001 - not this layout
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the converter's remarks on TorchScript internals
                return TS2EPConverter(ts, (example,)).convert().module()
        except Exception as exc:  # noqa: BLE001
            raise SpillHlsError(
                f"{path}: torch cannot export this TorchScript ({_first(exc)}); {POINTER}"
            ) from None
    raise SpillHlsError(f"{path}: the TorchScript module takes no input of {f} features per tick (--inputs)")


def _first(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0][:160] if text else type(exc).__name__
