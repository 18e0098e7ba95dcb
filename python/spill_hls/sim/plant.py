"""The machine a command runs on: `--plant 'latency=3 ripple_amp=1.5 ...'` or a machine.json.

One parser for every command that takes a plant (simulate, evaluate, verify, the experiments):
FIELD=VALUE pairs set SpillConfig fields to absolute values (numbers, `none` for an optional
field, comma-separated numbers for a tuple field such as `harmonics=60,90,120`); a path names a
machine.json, the file `spill-hls identify` writes (format "spill-hls machine", version 1: the
SpillConfig under "config", what identified it under "identification").
"""

from __future__ import annotations

import json
import math
import typing
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from spill_hls.errors import SpillHlsError
from spill_hls.sim.config import SpillConfig

MACHINE_FORMAT = "spill-hls machine"
MACHINE_VERSION = 1
#: machine.json files larger than this are refused before they are read
MAX_MACHINE_BYTES = 1 << 20


def _field_kinds() -> dict[str, str]:
    """'int', 'float', 'bool', 'tuple' or 'optional' (float or None) for every SpillConfig field."""
    hints = typing.get_type_hints(SpillConfig)
    kinds = {}
    for f in fields(SpillConfig):
        text = str(hints[f.name])
        if hints[f.name] is bool:
            kinds[f.name] = "bool"
        elif hints[f.name] is int:
            kinds[f.name] = "int"
        elif hints[f.name] is float:
            kinds[f.name] = "float"
        elif "tuple" in text:
            kinds[f.name] = "tuple"
        else:
            kinds[f.name] = "optional"
    return kinds


def _number(name: str, text: str, integer: bool = False) -> float | int:
    try:
        value = int(text) if integer else float(text)
    except ValueError:
        kind = "an integer" if integer else "a number"
        raise SpillHlsError(f"--plant {name}: {text!r} is not {kind}") from None
    if not math.isfinite(value):
        raise SpillHlsError(f"--plant {name}: {text!r} is not finite")
    return value


def _value(name: str, kind: str, text: str) -> Any:
    if kind == "int":
        return _number(name, text, integer=True)
    if kind == "float":
        return _number(name, text)
    if kind == "bool":
        if text.lower() not in ("true", "false"):
            raise SpillHlsError(f"--plant {name}: {text!r} is not true or false")
        return text.lower() == "true"
    if kind == "optional":
        return None if text.lower() == "none" else _number(name, text)
    return tuple(_number(name, t) for t in text.split(",") if t.strip()) if text.strip() else ()


def parse_pairs(spec: str, base: SpillConfig | None = None) -> SpillConfig:
    """`base` (the model's nominal machine by default) with the FIELD=VALUE pairs of `spec` set."""
    kinds = _field_kinds()
    changes: dict[str, Any] = {}
    for pair in spec.split():
        name, eq, text = pair.partition("=")
        if not eq or not name:
            raise SpillHlsError(f"--plant: {pair!r} is not FIELD=VALUE (or a machine.json file)")
        if name not in kinds:
            raise SpillHlsError(
                f"--plant: unknown field {name!r}; the fields are those of SpillConfig: {', '.join(kinds)}"
            )
        if name in changes:
            raise SpillHlsError(f"--plant: {name} is set twice")
        changes[name] = _value(name, kinds[name], text)
    if not changes:
        raise SpillHlsError("--plant: no FIELD=VALUE pair and no machine.json file")
    try:
        return replace(base or SpillConfig(), **changes)
    except ValueError as exc:
        raise SpillHlsError(f"--plant: {exc}") from None


def machine_document(cfg: SpillConfig, identification: dict[str, Any] | None = None) -> dict[str, Any]:
    """machine.json's content for `cfg` (lists for its tuples), with what identified it."""
    config = {k: list(v) if isinstance(v, tuple) else v for k, v in cfg.to_dict().items()}
    doc: dict[str, Any] = {"format": MACHINE_FORMAT, "version": MACHINE_VERSION, "config": config}
    if identification is not None:
        doc["identification"] = identification
    return doc


def read_machine(path: str | Path) -> tuple[SpillConfig, dict[str, Any]]:
    """The SpillConfig of a machine.json and the whole document; one line naming what is wrong."""
    p = Path(path)
    if not p.is_file():
        raise SpillHlsError(f"{p}: no such machine file")
    if p.stat().st_size > MAX_MACHINE_BYTES:
        raise SpillHlsError(f"{p}: {p.stat().st_size} bytes, more than a machine file holds")
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SpillHlsError(f"{p}: not a machine.json ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != MACHINE_FORMAT:
        raise SpillHlsError(f'{p}: not a machine.json (no "format": "{MACHINE_FORMAT}")')
    if doc.get("version") != MACHINE_VERSION:
        raise SpillHlsError(f"{p}: machine.json version {doc.get('version')!r}, this spill-hls reads 1")
    config = doc.get("config")
    if not isinstance(config, dict):
        raise SpillHlsError(f'{p}: no "config" object')
    unknown = set(config) - set(SpillConfig.field_names())
    if unknown:
        raise SpillHlsError(f"{p}: unknown SpillConfig field {sorted(unknown)[0]!r}")
    try:
        return SpillConfig(**config), doc
    except (TypeError, ValueError) as exc:
        raise SpillHlsError(f"{p}: {exc}") from None


def parse_plant(spec: str | None, base: SpillConfig | None = None) -> SpillConfig:
    """The machine named by a --plant argument: None is `base` (the nominal model), a path a
    machine.json, anything else FIELD=VALUE pairs on `base`."""
    if spec is None:
        return base or SpillConfig()
    text = spec.strip()
    if "=" not in text and (text.endswith(".json") or Path(text).exists()):
        return read_machine(text)[0]
    return parse_pairs(text, base)


def plant_label(cfg: SpillConfig, base: SpillConfig | None = None) -> str:
    """The fields where `cfg` differs from `base` (the nominal model), as FIELD=VALUE pairs."""
    ref = base or SpillConfig()
    out = []
    for name in SpillConfig.field_names():
        mine, theirs = getattr(cfg, name), getattr(ref, name)
        if mine != theirs:
            value = ",".join(f"{v:g}" for v in mine) if isinstance(mine, tuple) else f"{mine}"
            out.append(f"{name}={value}")
    return " ".join(out) or "nominal"
