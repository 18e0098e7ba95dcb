"""Files the commands write: checked before the work starts, written whole, never through a link.

`check_output_file` runs before any long work (training, a search, a closed loop), so that a
read-only folder or an existing file is refused in the first second rather than after an hour.
`atomic_path` writes beside the destination and renames into place: a reader never sees half a
file, an interrupt leaves the old one, and a symbolic link at the destination is replaced, never
followed (a project folder from someone else cannot point its report at ~/.bashrc).
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from spill_hls.errors import SpillHlsError


def _nearest_folder(path: Path) -> Path:
    """The closest existing ancestor of `path` (the folder it will be created in)."""
    for p in path.absolute().parents:
        if p.exists():
            if not p.is_dir():
                raise SpillHlsError(f"{path}: {p} is not a folder")
            return p
    raise SpillHlsError(f"{path}: no existing folder above it")


def probe_writable(folder: Path, what: Path | None = None) -> None:
    """Create and remove a file in `folder`; one line if that fails (read-only, /proc, full)."""
    probe = folder / f".spill-hls-probe-{secrets.token_hex(4)}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise SpillHlsError(f"{what or folder}: cannot write in {folder} ({exc.strerror})") from None


def check_output_file(
    path: str | Path, force: bool, suffixes: tuple[str, ...] = (), option: str = "-o", parents: bool = False
) -> Path:
    """Refuse an output file that exists (without --force), is not a file, is a link, has the
    wrong suffix, or lies in a folder that cannot be written (or does not exist, unless the
    writer creates it: `parents`). Returns it as a Path."""
    p = Path(path)
    if not parents and not p.absolute().parent.is_dir():
        raise SpillHlsError(f"{option}: folder {p.absolute().parent} does not exist")
    if suffixes and p.suffix.lower() not in suffixes:
        raise SpillHlsError(f"{option} must name a {' or '.join(suffixes)} file, got {p}")
    if p.is_symlink():
        raise SpillHlsError(f"{p} is a symbolic link; name the file itself")
    if p.exists() and not p.is_file():
        raise SpillHlsError(f"{p} exists and is not a file")
    if p.exists() and not force:
        raise SpillHlsError(f"{p} exists; pass --force to overwrite it")
    probe_writable(_nearest_folder(p), p)
    return p


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside `path`; on success rename it onto `path` (replacing a link
    there, not its target); on failure remove it."""
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.{secrets.token_hex(4)}.tmp{dest.suffix}")
    try:
        yield tmp
        os.replace(tmp, dest)
    finally:
        if tmp.exists() or tmp.is_symlink():
            tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write `text` (UTF-8) to `path` through a temporary file and a rename. A character UTF-8
    cannot encode (a lone surrogate: the non-UTF-8 byte of a file name, as Python keeps it) is
    written as '?' (D24)."""
    with atomic_path(path) as tmp:
        with open(tmp, "x", encoding="utf-8", errors="replace") as f:
            f.write(text)


def save_figure(fig: Any, path: str | Path, **savefig: Any) -> Path:
    """Write a Matplotlib figure as a PNG through `atomic_path` (whole, never through a link) and
    close it: every figure the commands write goes through here (M7, L12)."""
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", **savefig)
    finally:
        plt.close(fig)
    return Path(path)
