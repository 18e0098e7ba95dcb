"""Hash every file of every project `convert` writes for the shipped models on every backend.

A refactoring that must not change the generated code is checked by writing the hashes before
it and comparing after it:

    python bench/golden_projects.py --write /tmp/before.json      # at the old commit
    python bench/golden_projects.py --check /tmp/before.json      # after the change (exit 1: differs)

A model a backend refuses is recorded by its error line, so a refusal that changes is caught too.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import sys
import tempfile
from pathlib import Path

from spill_hls.artifact import BUILTIN_PREFIX, builtin_models
from spill_hls.convert.api import convert, model_hls_config
from spill_hls.convert.precision import HLSConfig, apply_overrides, load_config
from spill_hls.errors import SpillHlsError
from spill_hls.ir.core import BACKENDS


def project_hashes(root: Path) -> dict[str, str]:
    """sha256 of every file under `root`, by its path relative to `root`."""
    return {
        p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


#: Reuse settings each model is converted at: its own (auto unless its config says), and two fixed.
REUSE = {"": None, "#r1": 1, "#r8": 8}


def render_all(models: list[str] | None = None) -> dict[str, dict[str, str] | str]:
    """{"MODEL@BACKEND#REUSE": {file: sha256} or "error: ..."} for the shipped models on every backend."""
    names = models or sorted(builtin_models())
    out: dict[str, dict[str, str] | str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, backend, (tag, reuse) in itertools.product(names, BACKENDS, REUSE.items()):
            model = BUILTIN_PREFIX + name
            side = model_hls_config(model)
            cfg = load_config(side) if side is not None else HLSConfig()
            cfg = apply_overrides(cfg, backend=backend, reuse_factor=reuse)
            key = f"{model}@{backend}{tag}"
            dest = Path(tmp) / key.replace(":", "_")
            try:
                convert(model, dest, cfg)
            except SpillHlsError as exc:
                out[key] = f"error: {exc}"
                continue
            out[key] = project_hashes(dest)
    return out


def differences(old: dict, new: dict) -> list[str]:
    """One line per project or file that differs between two `render_all` results."""
    lines = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if a == b:
            continue
        if not isinstance(a, dict) or not isinstance(b, dict):
            lines.append(
                f"{key}: {a if not isinstance(a, dict) else 'project'} -> "
                f"{b if not isinstance(b, dict) else 'project'}"
            )
            continue
        for f in sorted(set(a) | set(b)):
            if a.get(f) != b.get(f):
                lines.append(
                    f"{key}: {f} {'differs' if f in a and f in b else 'added' if f in b else 'removed'}"
                )
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", type=Path, help="write the hashes to this JSON file")
    g.add_argument("--check", type=Path, help="compare against the hashes in this JSON file")
    ap.add_argument("models", nargs="*", help="shipped model names (default: all)")
    args = ap.parse_args()
    result = render_all(args.models or None)
    if args.write:
        args.write.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
        print(f"{len(result)} projects -> {args.write}")
        return 0
    old = json.loads(args.check.read_text())
    if args.models:
        old = {k: v for k, v in old.items() if k.split("@")[0][len(BUILTIN_PREFIX) :] in args.models}
    diff = differences(old, result)
    print("\n".join(diff) if diff else f"{len(result)} projects identical")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
