"""The check that an op lives in its own files: what names it is found only where allowed."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Where every op is also named: IR.md, kernels.h, the estimator, the frontend that emits it and
#: each backend's schedule of it.
SHARED = {
    "python/spill_hls/convert/IR.md",
    "hls_templates/firmware/kernels.h",
    "python/spill_hls/hls/backends/vitis/__init__.py",
    "python/spill_hls/hls/backends/oneapi/__init__.py",
    "python/spill_hls/estimate/estimate.py",
    "python/spill_hls/convert/frontend.py",
}


def assert_lives_in_own_files(pattern: str, own: set[str]) -> None:
    """git grep -E `pattern` over the sources hits the op's `own` files (its module first) and SHARED only."""
    if not (ROOT / ".git").exists() or shutil.which("git") is None:
        pytest.skip("needs the git checkout")
    hits = subprocess.run(
        ["git", "grep", "-l", "-E", pattern, "--", "python", "cpp", "hls_templates", "CMakeLists.txt"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    module = next(f for f in sorted(own) if f.endswith(".py"))
    assert module in hits and set(hits) <= own | SHARED, sorted(set(hits) - own - SHARED)
