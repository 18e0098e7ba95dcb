"""`verify --stress` (issue 31, H3's verify set): the stress sequences through the emulator and the
csim and the gap spills' closed loop, for the PID and the observer (the emulator against the csim
on the stress sequences for every other kind: tests/test_emulator.py)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from _cli import one_error_line

from spill_hls.convert.api import convert
from spill_hls.sim.gaps import STRESS
from spill_hls.verify.check import verify_project
from spill_hls.verify.stress import GAP_TOLERANCE, StressResult

needs_csim = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None, reason="cmake and g++ build the csim"
)


@needs_csim
@pytest.mark.parametrize("name", ["pid", "observer"])
def test_h3_verify_stress_passes(tmp_path: Path, name: str) -> None:
    convert(f"builtin:{name}", tmp_path / name)
    r = verify_project(tmp_path / name, spills=2, csim_spills=1, estimate=False, stress=4)
    st = r.stress
    assert st is not None and st.bit is not None and st.bit.bit_exact, st and st.bit and st.bit.summary()
    assert st.bit.spills == len(STRESS) and all(st.finite.values()) and st.gap_spills == 4
    assert abs(st.gap_loss) <= GAP_TOLERANCE and not r.failures, r.failures
    assert r.summary()["stress"]["passed"]


def test_a_non_finite_action_or_a_gap_loss_fails_verify() -> None:
    bad = StressResult(STRESS, {c: c != "no-beam" for c in STRESS}, None, 8, 0.9, 0.85)
    assert bad.failures == [
        "stress no-beam: a non-finite action",
        f"gap spills: mean SDF float - fixed +0.0500 beyond +-{GAP_TOLERANCE:g}",
    ]
    assert np.isclose(bad.gap_loss, 0.05)


def test_stress_bounds_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    line = one_error_line(capsys, "verify", tmp_path, "--stress", "5000")
    assert "--stress takes 0-1000" in line
