"""The reference spills in tests: their statistics as recorded numbers, and the files where present.

The files (Mu2e-doc-33344) are third-party with no licence and are never part of the repository;
tests/data/reference_stats.json records what they measure, so a fresh clone can still check the
model against them. Tests that need the files themselves skip with one line where they are absent.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from spill_hls.sim.reference import REFERENCE_ENV, default_reference_dir

RECORD = Path(__file__).resolve().parent / "data" / "reference_stats.json"


def recorded() -> dict:
    """{"stats": {file: {statistic: value}}, "sha256": {file: hex}, "note": ...}."""
    return json.loads(RECORD.read_text())


def reference_dir_or_skip() -> Path:
    """The folder holding the reference files, or skip the calling test with a one-line reason."""
    d = default_reference_dir()
    if d is None:
        pytest.skip(f"reference spills absent (set ${REFERENCE_ENV} or use ../shared/reference-spills)")
    return d
