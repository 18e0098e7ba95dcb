"""Reading a user's YAML configuration as untrusted input, and showing its values in messages.

A config file may come from someone else, so it is read with limits: at most MAX_BYTES of UTF-8
text, plain data only (safe_load), no aliases (a few hundred bytes of `&a [*a, *a, ...]` expand
to billions of nodes when a value is walked or printed), bounded nesting. Every failure is one
SpillHlsError line. `shown` prints a value in an error message without expanding it.
"""

from __future__ import annotations

import re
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


#: Numbers as YAML 1.2 writes them: decimal integers (no leading zero), and decimal floats with
#: .inf and .nan. YAML 1.1 (PyYAML's) also reads 010 as 8, 0x10 as 16, 0b11 as 3, 1_000 as 1000
#: and 4:10 as 250 (L5).
_INT = re.compile(r"[-+]?(0|[1-9][0-9]*)")
_FLOAT = re.compile(
    r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?|[-+]?\.(inf|Inf|INF)|\.(nan|NaN|NAN)"
)


def _not_decimal(text: str) -> str:
    return f"number {shown(text)} is not plain decimal (YAML 1.1 would read it in another base)"


class _Refused(yaml.constructor.ConstructorError):
    """A construct the reader refuses (its `problem` says which), at its node's line."""


class _NoAliasLoader(yaml.SafeLoader):
    """safe_load that refuses aliases (`*name`) outright, a key repeated in one mapping (M13: the
    last one silently won), and numbers YAML 1.1 reads in another base (L5)."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, "aliases are refused", event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            seen: set[Any] = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    repeated = key in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: SafeLoader refuses it itself
                    continue
                if repeated:
                    raise _Refused(None, None, f"duplicate key {shown(key)}", key_node.start_mark)
        return super().construct_mapping(node, deep)

    def construct_decimal_int(self, node: Any) -> Any:
        text = str(self.construct_scalar(node))
        if not _INT.fullmatch(text):
            raise _Refused(None, None, _not_decimal(text), node.start_mark)
        return super().construct_yaml_int(node)

    def construct_decimal_float(self, node: Any) -> Any:
        text = str(self.construct_scalar(node))
        if not _FLOAT.fullmatch(text):
            raise _Refused(None, None, _not_decimal(text), node.start_mark)
        return super().construct_yaml_float(node)


_NoAliasLoader.add_constructor("tag:yaml.org,2002:int", _NoAliasLoader.construct_decimal_int)
_NoAliasLoader.add_constructor("tag:yaml.org,2002:float", _NoAliasLoader.construct_decimal_float)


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
    except _Refused as exc:
        line = exc.problem_mark.line + 1 if exc.problem_mark else "?"
        raise SpillHlsError(f"{path}: {exc.problem}, at line {line}") from None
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
