"""Tampering with a nested JSON-like mapping by path (the IR and emulator-program tests)."""

from __future__ import annotations

from typing import Any


def set_path(d: Any, path: tuple[Any, ...], value: Any) -> None:
    """d[path[0]][path[1]]...[path[-1]] = value."""
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
