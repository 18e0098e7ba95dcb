"""Where `convert` may write a project, and how a new project replaces an old one.

A project is rendered into a fresh hidden folder beside the destination and swapped in with a
rename, so the destination always holds either the old complete project or the new one (an
interrupt or an error while writing leaves the old one untouched, and the source model, which may
live inside it, is still there while the new project is written). `--force` replaces only a
folder that holds a spill-hls project (its ir.json starts with the IR header) or is empty;
`/`, $HOME, a repository root and the current folder (or one holding it) are never replaced.

Every project lists the files convert wrote in MANIFEST (sha256sum's format). `--force` replaces
only those (and verify's report); anything else in the folder (Vitis results, a user's notes) is
carried over into the new project and listed, and a listed file changed since convert wrote it is
refused rather than lost (M8). convert and verify lock the folder, so a verify never writes the
old design's report into the new project (L17).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import fcntl
import hashlib
import os
import re
import secrets
import shutil
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from spill_hls.errors import SpillHlsError
from spill_hls.ir import IR_FORMAT
from spill_hls.untrusted import display

#: The list of the files convert wrote into a project, one "SHA256  PATH" line each (sha256sum -c).
MANIFEST = "manifest.sha256"
#: What verify writes into a project (verify/report.py FILES): replaced by --force like the project.
VERIFY_FILES = ("verify_report.md", "verify_report.json", "verify_sdf.png", "verify_worst_spill.png")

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
        carry_plan(out)  # refuses a project whose own files were edited, before any work
        with project_lock(out, exclusive=True):  # refuses while a verify runs on it
            pass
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
    keep_old = False
    try:
        yield stage
        write_manifest(stage)
        if not (out.is_dir() and any(out.iterdir())):
            _swap_in(stage, out)
            return
        with project_lock(out, exclusive=True):
            carried = carry_plan(out)
            clash = [rel for rel in carried if os.path.lexists(stage / rel)]
            if clash:
                raise SpillHlsError(
                    f"{out / clash[0]}: not written by convert, and the new project writes a file of that "
                    "name; move it out of the project, then convert --force again"
                )
            _swap_in(stage, out)  # the old project is now at `stage`
            keep_old = True
            with _no_interrupt():
                for rel in carried:
                    (out / rel).parent.mkdir(parents=True, exist_ok=True)
                    os.replace(stage / rel, out / rel)
            keep_old = False
        if carried:
            shown = ", ".join(display(rel) for rel in carried[:10]) + (", ..." if len(carried) > 10 else "")
            sys.stderr.write(f"kept {len(carried)} entries convert did not write in {out}: {shown}\n")
    except OSError as exc:
        if keep_old:  # never delete the rest of a user's files: say where they are
            raise SpillHlsError(
                f"{out}: the new project is in place, but carrying over the files convert did not write "
                f"failed ({exc.strerror}); the rest are in {stage}"
            ) from None
        raise
    finally:
        if not keep_old:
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


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_manifest(root: Path) -> None:
    """List every file under `root` (a staged project) with its sha256 in root/MANIFEST."""
    files = sorted(p for p in root.rglob("*") if p.is_file() and not p.is_symlink())
    lines = [f"{_sha256(p)}  {p.relative_to(root).as_posix()}\n" for p in files if p.name != MANIFEST]
    (root / MANIFEST).write_text("".join(lines), encoding="utf-8")


def _read_manifest(project: Path) -> dict[str, str]:
    """{path: sha256} of the files convert wrote into `project`; one line if there is no manifest."""
    path = project / MANIFEST
    try:
        if path.is_symlink() or not path.is_file():
            raise OSError
        text = path.read_text(encoding="utf-8")
        entries = [line.split("  ", 1) for line in text.splitlines()]
        if any(len(e) != 2 or len(e[0]) != 64 for e in entries):
            raise ValueError
    except (OSError, ValueError):
        raise SpillHlsError(
            f"{project} has no readable {MANIFEST} (written by an older spill-hls, or copied): convert "
            "cannot tell its own files from yours there; remove the folder, or convert into a new one"
        ) from None
    return {rel: digest for digest, rel in entries}


def carry_plan(project: Path) -> list[Path]:
    """The entries of `project` convert did not write (relative paths, files or whole folders), to
    be carried over into the new project; one line naming a file convert wrote that has changed."""
    wrote = _read_manifest(project)
    folders = {p.as_posix() for rel in wrote for p in Path(rel).parents}
    keep: list[Path] = []

    def walk(rel: Path) -> None:
        with os.scandir(project / rel) as it:
            entries = sorted(it, key=lambda e: e.name)
        for e in entries:
            sub = rel / e.name
            key = sub.as_posix()
            if key in wrote:
                if e.is_symlink() or not e.is_file() or _sha256(project / sub) != wrote[key]:
                    raise SpillHlsError(
                        f"{project / sub} was changed since convert wrote it; move it out of the "
                        "project (or restore it), then convert --force again"
                    )
            elif key == MANIFEST or (rel == Path() and e.name in VERIFY_FILES):
                continue
            elif key in folders and e.is_dir(follow_symlinks=False):
                walk(sub)
            else:
                keep.append(sub)

    walk(Path())
    return keep


@contextmanager
def project_lock(folder: Path, exclusive: bool) -> Iterator[None]:
    """Hold a lock on the project folder: exclusive while convert replaces it, shared while verify
    reads it and writes its report; one line if the other command holds it (L17)."""
    if folder.is_symlink():
        raise SpillHlsError(f"{folder}: the project folder is a symbolic link; spill-hls refuses links")
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    except OSError as exc:
        raise SpillHlsError(f"{folder}: cannot open the project folder ({exc.strerror})") from None
    try:
        try:
            fcntl.flock(fd, (fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH) | fcntl.LOCK_NB)
        except BlockingIOError:
            other = "a verify is running on it" if exclusive else "a convert --force is replacing it"
            raise SpillHlsError(f"{folder}: {other}; try again when it has finished") from None
        if os.fstat(fd).st_ino != os.stat(folder).st_ino:  # replaced between the open and the lock
            raise SpillHlsError(f"{folder}: a convert --force replaced it meanwhile; try again")
        yield
    finally:
        os.close(fd)
