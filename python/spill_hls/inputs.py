"""Files the commands read: plain files only, opened without blocking.

A FIFO named as a configuration or as a project's ir.json would block `open()` forever (a reader
waits for a writer); a device would be read as if it were a file. Both are refused in one line
before a byte is read (L9).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from spill_hls.errors import SpillHlsError


def read_regular(path: str | Path, limit: int, what: str = "file") -> bytes:
    """At most `limit` + 1 bytes of the plain file `path` (the caller refuses more than `limit`).
    FileNotFoundError passes through; a folder, FIFO, socket or device is one SpillHlsError."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as f:
        mode = os.fstat(f.fileno()).st_mode
        if not stat.S_ISREG(mode):
            kinds = {stat.S_IFDIR: "a folder", stat.S_IFIFO: "a FIFO"}
            kind = kinds.get(stat.S_IFMT(mode), "a device or socket")
            raise SpillHlsError(f"{what} {path} is {kind}, not a plain file")
        return f.read(limit + 1)
