"""Files the commands read (a model, an ir.json, a config): plain files only, read within a bound.

A project folder or a model may come from someone else, so a read never takes more than its
bound in memory or time: the file is opened without blocking (a FIFO cannot hang the command),
must be a regular file (not /dev/zero, a folder or a socket), and is refused in one line when its
size exceeds the bound, before anything is read. `sha256_file` hashes in chunks; `read_regular`
is the same open for a caller that words its own size refusal.
"""

from __future__ import annotations

import hashlib
import os
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

from spill_hls.errors import SpillHlsError

_CHUNK = 1 << 20
_KINDS = {stat.S_IFDIR: "a folder", stat.S_IFIFO: "a FIFO"}


def _kind(mode: int) -> str:
    return _KINDS.get(stat.S_IFMT(mode), "a device or socket")


def _mib(n: int) -> str:
    return f"{n / 2**20:.0f} MiB" if n >= 1 << 20 else f"{n} bytes"


@contextmanager
def open_bounded(path: str | Path, limit: int, what: str = "a file") -> Iterator[BinaryIO]:
    """`path` opened for reading: a regular file of at most `limit` bytes, else one line. `what`
    names the file in messages, with its article ("a model file")."""
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise SpillHlsError(f"{p}: cannot read {what} ({exc.strerror})") from None
    f = os.fdopen(fd, "rb")
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise SpillHlsError(f"{p}: {_kind(st.st_mode)}, not a regular file; {what} is a plain file")
        if st.st_size > limit:
            raise SpillHlsError(f"{p}: {_mib(st.st_size)}, more than {what} holds (at most {_mib(limit)})")
        yield f
    finally:
        f.close()


def read_bounded(path: str | Path, limit: int, what: str = "a file") -> bytes:
    """The bytes of `path` (a regular file of at most `limit` bytes); one line otherwise. A file
    that grows while it is read is refused too."""
    with open_bounded(path, limit, what) as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise SpillHlsError(f"{path}: more than {what} holds (at most {_mib(limit)})")
    return data


def sha256_file(path: str | Path, limit: int, what: str = "a file") -> str:
    """The SHA-256 of `path`, read in chunks (never whole in memory), within `limit` bytes."""
    h = hashlib.sha256()
    n = 0
    with open_bounded(path, limit, what) as f:
        while chunk := f.read(_CHUNK):
            n += len(chunk)
            if n > limit:
                raise SpillHlsError(f"{path}: more than {what} holds (at most {_mib(limit)})")
            h.update(chunk)
    return h.hexdigest()


def read_regular(path: str | Path, limit: int, what: str = "file") -> bytes:
    """At most `limit` + 1 bytes of the plain file `path` (the caller refuses more than `limit`).
    FileNotFoundError passes through; a folder, FIFO, socket or device is one SpillHlsError."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as f:
        mode = os.fstat(f.fileno()).st_mode
        if not stat.S_ISREG(mode):
            raise SpillHlsError(f"{what} {path} is {_kind(mode)}, not a plain file")
        return f.read(limit + 1)
