"""Reading a user's YAML configuration as untrusted input, and showing its values in messages.

A config file may come from someone else, so it is read with limits: at most MAX_BYTES of UTF-8
text, plain data only (safe_load), no aliases (a few hundred bytes of `&a [*a, *a, ...]` expand
to billions of nodes when a value is walked or printed), bounded nesting. Every failure is one
SpillHlsError line. `shown` prints a value in an error message without expanding it.
"""

from __future__ import annotations

import reprlib
from pathlib import Path
from typing import Any

import yaml

from spill_hls.errors import SpillHlsError
from spill_hls.inputs import read_regular

#: A configuration is a few dozen lines; anything this large is not one.
MAX_BYTES = 1 << 20

_SHOWN = reprlib.Repr()
_SHOWN.maxstring = 40
_SHOWN.maxother = 40
_SHOWN.maxlong = 24


def shown(v: Any) -> str:
    """A short, bounded rendering of a config value: scalars abbreviated, containers by type."""
    if v is None or isinstance(v, (bool, int, float, str)):
        return _SHOWN.repr(v)
    return f"a {type(v).__name__}"


class _NoAliasLoader(yaml.SafeLoader):
    """safe_load that refuses aliases (`*name`) outright."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, "aliases are refused", event.start_mark)
        return super().compose_node(parent, index)


def read_yaml(path: Path) -> Any:
    """The data of the YAML file `path`, under the limits above."""
    try:
        if path.is_dir():
            raise SpillHlsError(f"config {path} is a folder, not a YAML file")
        data = read_regular(path, MAX_BYTES, "config")  # a FIFO would block open() forever (L9)
    except FileNotFoundError:
        raise SpillHlsError(f"config file not found: {path}") from None
    if len(data) > MAX_BYTES:
        raise SpillHlsError(f"{path}: larger than {MAX_BYTES >> 20} MiB; not a configuration")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpillHlsError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    try:
        return yaml.load(text, Loader=_NoAliasLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.composer.ComposerError as exc:
        if exc.problem == "aliases are refused":
            line = exc.problem_mark.line + 1 if exc.problem_mark else "?"
            raise SpillHlsError(f"{path}: YAML aliases (*name) are refused, at line {line}") from None
        raise SpillHlsError(f"{path}: not valid YAML{_at(exc)}") from None
    except yaml.YAMLError as exc:
        raise SpillHlsError(f"{path}: not valid YAML{_at(exc)}") from None
    except RecursionError:
        raise SpillHlsError(f"{path}: YAML nested too deeply") from None
    except ValueError:  # the constructor's int(): a literal beyond Python's digit limit
        raise SpillHlsError(f"{path}: not valid YAML (a number too long to read)") from None


def _at(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    return f" at line {mark.line + 1}" if mark is not None else ""
