"""Fixtures shared by the test modules."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest

from spill_hls.cli import main


@pytest.fixture(scope="session")
def quick_table1(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One complete `experiment table1 --quick` (its 14 cells cached), trained once per session.

    Tests copy it (`copy_without`) rather than train the quick table again; none writes into it."""
    out = tmp_path_factory.mktemp("quick") / "exp"
    assert main(["experiment", "table1", "--quick", "--quiet", "-o", str(out)]) == 0
    return out


@pytest.fixture
def copy_without(quick_table1: Path, tmp_path: Path):
    """copy_without(*globs): a copy of quick_table1 whose cells matching the globs are deleted."""

    def copy(*globs: str) -> Path:
        out = Path(tempfile.mkdtemp(dir=tmp_path)) / "exp"  # a fresh folder on every call
        shutil.copytree(quick_table1, out)
        for pattern in globs:
            for path in (out / "cells").glob(pattern):
                path.unlink()
        return out

    return copy
