"""Which existing files `spill-hls experiment NAME -o DIR` may rewrite without --force.

An experiment rewrites DIR/NAME.md, NAME.json (and NAME.png for a figure) on every run, which is
how its tables are built up over several runs. Those files are its own when DIR/NAME.json is a
JSON object whose "experiment" is NAME (every experiment writes one); anything else at those
paths (a user's notes in table1.md) is refused unless --force, before any cell is trained.
"""

from __future__ import annotations

import json
from pathlib import Path

from spill_hls.errors import SpillHlsError

SUFFIXES = (".md", ".json", ".png")
_MAX_JSON = 64 << 20


def written_by_experiment(root: Path, name: str) -> bool:
    """Whether DIR/NAME.json is the record an earlier run of experiment NAME wrote."""
    record = root / f"{name}.json"
    if record.is_symlink() or not record.is_file() or record.stat().st_size > _MAX_JSON:
        return False
    try:
        data = json.loads(record.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and data.get("experiment") == name


def check_experiment_outputs(root: Path, name: str, force: bool) -> None:
    """Refuse to start if the experiment would overwrite files it did not write (without --force)."""
    existing = [
        root / f"{name}{s}"
        for s in SUFFIXES
        if (root / f"{name}{s}").exists() or (root / f"{name}{s}").is_symlink()
    ]
    for p in existing:
        if p.is_symlink() or not p.is_file():
            raise SpillHlsError(f"{p} is not a plain file; remove it or choose another -o")
    if existing and not force and not written_by_experiment(root, name):
        raise SpillHlsError(
            f"{existing[0]} exists and was not written by `spill-hls experiment {name}`; "
            "pass --force to overwrite it"
        )
