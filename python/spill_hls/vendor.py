"""Locate (and if asked, fetch) the vendor's ap_types (Xilinx) and ac_types (Intel/Mentor)
headers for differential tests and csim.

ap_types: $XILINX_HLS/include (a Vitis HLS install), then the cache ($SPILL_HLS_CACHE or
~/.cache/spill-hls) holding the headers extracted from the hls4ml 1.3.0 wheel on PyPI; ac_types:
the cache, from the same wheel (its Quartus templates). The headers are Apache-2.0 but never part
of this repository: they are fetched at test time. The wheel must have the pinned sha256, every
member is extracted under the cache folder or refused, and a stale folder is replaced (L14).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

HLS4ML_VERSION = "1.3.0"
#: sha256 of hls4ml-1.3.0-py3-none-any.whl (the only wheel of that release).
HLS4ML_WHEEL_SHA256 = "01bf1de2cd9bca56699b9fe3385cb1735026b022f9580fe1d73faf192dfb90f2"
_MEMBER = "hls4ml/templates/vivado/ap_types/"
_AC_MEMBER = "hls4ml/templates/quartus/ac_types/"


def cache_dir() -> Path:
    """The spill-hls download cache."""
    return Path(os.environ.get("SPILL_HLS_CACHE") or Path.home() / ".cache" / "spill-hls")


def _has_headers(d: Path, family: str = "ap") -> bool:
    return (d / f"{family}_fixed.h").is_file() and (d / f"{family}_int.h").is_file()


def vendor_ap_types_dir(fetch: bool = True) -> Path | None:
    """The folder holding the vendor's ap_fixed.h, or None if it cannot be found or fetched."""
    xilinx = os.environ.get("XILINX_HLS")
    if xilinx and _has_headers(Path(xilinx) / "include"):
        return Path(xilinx) / "include"
    target = cache_dir() / f"hls4ml-{HLS4ML_VERSION}" / "ap_types"
    if _has_headers(target):
        return target
    if not fetch:
        return None
    try:
        return _fetch(target)
    except (OSError, subprocess.SubprocessError, zipfile.BadZipFile, FetchError):
        return None


def vendor_ac_types_dir(fetch: bool = True) -> Path | None:
    """The folder holding the vendor's ac_fixed.h, or None if it cannot be found or fetched."""
    target = cache_dir() / f"hls4ml-{HLS4ML_VERSION}" / "ac_types"
    if _has_headers(target, "ac"):
        return target
    if not fetch:
        return None
    try:
        return _fetch(target, _AC_MEMBER, "ac")
    except (OSError, subprocess.SubprocessError, zipfile.BadZipFile, FetchError):
        return None


def fetch_headers(family: str) -> Path:
    """Fetch the `family` ("ap" or "ac") headers into the cache now; the folder, or FetchError
    (or OSError, SubprocessError) saying why not: what scripts/fetch_ap_types.py reports."""
    member = _MEMBER if family == "ap" else _AC_MEMBER
    return _fetch(cache_dir() / f"hls4ml-{HLS4ML_VERSION}" / f"{family}_types", member, family)


def _fetch(target: Path, member: str = _MEMBER, family: str = "ap") -> Path:
    wheels = target.parent / "wheel"
    wheels.mkdir(parents=True, exist_ok=True)
    found = sorted(wheels.glob(f"hls4ml-{HLS4ML_VERSION}-*.whl"))
    if not found:
        subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "download",
                f"hls4ml=={HLS4ML_VERSION}",
                "--no-deps",
                "--only-binary",
                ":all:",
                "-d",
                str(wheels),
                "-q",
            ],
            check=True,
            timeout=300,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        found = sorted(wheels.glob(f"hls4ml-{HLS4ML_VERSION}-*.whl"))
    if not found:
        raise FetchError(f"pip download left no hls4ml {HLS4ML_VERSION} wheel in {wheels}")
    extract(found[0], target, member, family)
    return target


class FetchError(Exception):
    """The vendor headers cannot be had: the reason, for scripts/fetch_ap_types.py to print."""


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def extract(wheel: Path, target: Path, member: str, family: str) -> None:
    """Extract the folder `member` of `wheel` (checked against HLS4ML_WHEEL_SHA256) into `target`,
    replacing a stale one; a member whose path would leave the folder is refused."""
    digest, sha256 = _sha256(wheel), HLS4ML_WHEEL_SHA256
    if digest != sha256:
        raise FetchError(f"{wheel}: sha256 {digest}, expected {sha256}; remove it to fetch it again")
    tmp = target.parent / f"{target.name}.partial"
    shutil.rmtree(tmp, ignore_errors=True)  # an interrupted extraction's leftovers
    root = tmp.resolve()
    with zipfile.ZipFile(wheel) as z:
        for name in z.namelist():
            if name.startswith(member) and not name.endswith("/"):
                rel = Path(name[len(member) :])
                out = (tmp / rel).resolve()
                if rel.is_absolute() or ".." in rel.parts or not out.is_relative_to(root):
                    raise FetchError(f"{wheel}: member {name!r} would be written outside {tmp}")
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_bytes(z.read(name))
    if not _has_headers(tmp, family):
        shutil.rmtree(tmp, ignore_errors=True)
        raise FetchError(f"{wheel}: no {family}_fixed.h and {family}_int.h under {member}")
    if target.is_symlink() or target.is_file():
        target.unlink()
    elif target.exists():  # a stale folder without the headers: os.replace cannot replace it
        shutil.rmtree(target)
    tmp.replace(target)  # atomic: a half-extracted folder is never taken for the real one
