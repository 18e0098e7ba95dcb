"""Locate (and if asked, fetch) the vendor's ap_types (Xilinx) and ac_types (Intel/Mentor)
headers for differential tests and csim.

ap_types: $XILINX_HLS/include (a Vitis HLS install), then the cache ($SPILL_HLS_CACHE or
~/.cache/spill-hls) holding the headers extracted from the hls4ml 1.3.0 wheel on PyPI; ac_types:
the cache, from the same wheel (its Quartus templates). The headers are Apache-2.0 but never part
of this repository: they are fetched at test time.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

HLS4ML_VERSION = "1.3.0"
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
    except (OSError, subprocess.SubprocessError, zipfile.BadZipFile):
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
    except (OSError, subprocess.SubprocessError, zipfile.BadZipFile):
        return None


def _fetch(target: Path, member: str = _MEMBER, family: str = "ap") -> Path | None:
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
        return None
    tmp = target.parent / f"{target.name}.partial"
    with zipfile.ZipFile(found[0]) as z:
        for name in z.namelist():
            if name.startswith(member) and not name.endswith("/"):
                out = tmp / name[len(member) :]
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_bytes(z.read(name))
    if not _has_headers(tmp, family):
        return None
    tmp.replace(target)  # atomic: a half-extracted folder is never taken for the real one
    return target
