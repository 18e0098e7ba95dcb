"""Where the converter's resources live, for an editable install (source tree) and an installed wheel.

The wheel installs cpp/fixed and cpp/ap_types under spill_hls/include and hls_templates/ under
spill_hls/hls_templates (see the top-level CMakeLists.txt); the editable install finds them in
the source tree instead.
"""

from __future__ import annotations

from pathlib import Path

import spill_hls
from spill_hls.errors import SpillHlsError

# The source tree first: an editable install's package copies are snapshots of install time.
_SOURCE_ROOT = Path(spill_hls.__file__).resolve().parent.parent.parent  # python/spill_hls -> root
_PACKAGES = [Path(p) for p in spill_hls.__path__]


def _first_existing(candidates: list[Path], what: str) -> Path:
    for c in candidates:
        if c.is_dir():
            return c
    tried = ", ".join(str(c) for c in candidates)
    raise SpillHlsError(f"cannot find {what} (looked in {tried}); reinstall spill-hls")


def templates_dir() -> Path:
    """The Jinja templates of a generated project."""
    candidates = [_SOURCE_ROOT / "hls_templates", *(p / "hls_templates" for p in _PACKAGES)]
    for c in candidates:
        if (c / "firmware" / "kernels" / "begin.h").is_file():
            return c
    return _first_existing(candidates, "hls_templates")


def include_dir() -> Path:
    """The folder holding `fixed/` (the core) and `ap_types/` (our ap_types-compatible headers)."""
    for base in (_SOURCE_ROOT / "cpp", *(p / "include" for p in _PACKAGES)):
        if (base / "ap_types" / "ap_fixed.h").is_file() and (base / "fixed").is_dir():
            return base
    raise SpillHlsError(
        "cannot find spill-hls's ap_types-compatible headers (include/ap_types/ap_fixed.h); "
        "reinstall spill-hls"
    )
