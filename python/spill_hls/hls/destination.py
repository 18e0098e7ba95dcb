"""Where `convert` may write a project, and how a new project replaces an old one.

A project is rendered into a fresh hidden folder beside the destination and swapped in with a
rename, so the destination always holds either the old complete project or the new one (an
interrupt or an error while writing leaves the old one untouched, and the source model, which may
live inside it, is still there while the new project is written). `--force` replaces only a
folder that holds a spill-hls project (its ir.json starts with the IR header) or is empty;
`/`, $HOME, a repository root and the current folder (or one holding it) are never replaced.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import os
import re
import secrets
import shutil
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from spill_hls.errors import SpillHlsError
from spill_hls.ir import IR_FORMAT

_HEADER = re.compile(rb'^\s*\{\s*"format"\s*:\s*"' + re.escape(IR_FORMAT.encode()) + rb'"')


def is_project(folder: Path) -> bool:
    """Whether `folder` holds a project written by spill-hls (ir.json with the IR header)."""
    ir = folder / "ir.json"
    if ir.is_symlink() or not ir.is_file():
        return False
    try:
        with open(ir, "rb") as f:
            return bool(_HEADER.match(f.read(256)))
    except OSError:
        return False


def _protected(resolved: Path) -> str | None:
    """Why `resolved` must never be replaced, or None."""
    if resolved == Path(resolved.anchor):
        return "is the file system root"
    if resolved == Path.home().resolve():
        return "is your home folder ($HOME)"
    if (resolved / ".git").exists():
        return "is the root of a repository (it holds .git)"
    cwd = Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        return "is the current folder or holds it"
    return None


def check_destination(out: Path, force: bool) -> None:
    """Refuse, before any work, a destination `convert` cannot or must not (re)place."""
    if out.is_symlink():
        raise SpillHlsError(f"{out} is a symbolic link; name the project folder itself")
    if out.exists() and not out.is_dir():
        raise SpillHlsError(f"{out} exists and is not a folder")
    resolved = out.resolve()
    why = _protected(resolved)
    if out.is_dir() and why is not None:
        raise SpillHlsError(f"{out} {why}; convert writes a project folder of its own, choose another")
    if out.is_dir() and any(out.iterdir()):
        if not is_project(out):
            raise SpillHlsError(
                f"{out} exists and is not a spill-hls project (no ir.json written by "
                "spill-hls); choose an empty or new folder"
            )
        if not force:
            raise SpillHlsError(f"{out} holds a spill-hls project; pass --force to replace it")
    parent = resolved.parent
    existing = next((p for p in (parent, *parent.parents) if p.exists()), None)
    if existing is None or not existing.is_dir():
        raise SpillHlsError(f"{out}: the folder above it is not a folder")
    try:  # a real probe: permission bits do not stop root, and a read-only mount ignores them
        _make_stage(existing, out.name).rmdir()
    except OSError as exc:
        raise SpillHlsError(f"{out}: cannot write in {existing} ({exc.strerror})") from None


def _make_stage(parent: Path, name: str) -> Path:
    """A new empty folder beside the destination (mode from the umask, like any mkdir)."""
    while True:
        stage = parent / f".{name}.spill-hls-{secrets.token_hex(4)}"
        try:
            stage.mkdir()
            return stage
        except FileExistsError:
            continue


@contextmanager
def staged_project(out: Path) -> Iterator[Path]:
    """Yield an empty folder to write the project into; on success, swap it into `out`."""
    parent = out.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    stage = _make_stage(parent, out.name)
    try:
        yield stage
        _swap_in(stage, out)
    finally:
        shutil.rmtree(stage, ignore_errors=True)  # the old project after a swap, or the partial new one


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths (Linux renameat2); False where the system cannot."""
    libc_name = ctypes.util.find_library("c")
    if libc_name is None:
        return False
    libc = ctypes.CDLL(libc_name, use_errno=True)
    fn = getattr(libc, "renameat2", None)
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


@contextmanager
def _no_interrupt() -> Iterator[None]:
    """Defer SIGINT across a few system calls (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda sig, frame: pending.append(sig))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if pending:
            raise KeyboardInterrupt


def _swap_in(stage: Path, out: Path) -> None:
    """Put `stage` at `out`; the previous contents of `out` (if any) end up at `stage`."""
    if not out.exists() or (out.is_dir() and not any(out.iterdir())):
        os.replace(stage, out)  # a missing or empty destination: one atomic rename
        return
    if _exchange(stage, out):
        return
    with _no_interrupt():  # no atomic exchange here: two renames, not to be cut in between
        old = _make_stage(stage.parent, out.name)
        os.replace(out, old)
        os.replace(stage, out)
        os.replace(old, stage)
