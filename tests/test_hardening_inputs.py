"""Bounded work and validated input (issue 31, reliability review 2026-12-25: M4-M6, M13-M15,
L1-L6, L8, L10, L16, L18): every test names its defect and failed before its fix."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import torch
from _cli import one_error_line

from spill_hls.artifact import builtin_models, read_artifact
from spill_hls.errors import SpillHlsError


def _builtin(name: str) -> dict:
    return torch.load(builtin_models()[name], weights_only=True)


def _saved(tmp_path: Path, payload: dict, name: str = "m.pt") -> Path:
    torch.save(payload, tmp_path / name)
    return tmp_path / name


# ----- model files
def test_m4_stride0_view_refused(capsys, tmp_path):
    """M4: a 3 KB model.pt with a stride-0 view of 2^24 elements is refused before any value is
    touched (2^30 took 7.5 GB and 16 s before the one-line refusal)."""
    p = _builtin("pid")
    p["state_dict"]["gp"] = torch.zeros(1).expand(2**24)
    path = _saved(tmp_path, p, "view.pt")
    assert path.stat().st_size < 10_000
    with pytest.raises(SpillHlsError, match="overlapping view"):
        read_artifact(path)
    t0 = time.perf_counter()
    line = one_error_line(capsys, "evaluate", path, "--spills", "1")
    assert "overlapping view" in line and time.perf_counter() - t0 < 5


def test_l3_meta_device_tensor_refused(capsys, tmp_path):
    """L3: a tensor on the meta device was a traceback (Tensor.item() on meta tensors)."""
    p = _builtin("pid")
    p["state_dict"]["gp"] = torch.zeros(1, device="meta")
    path = _saved(tmp_path, p, "meta.pt")
    assert "meta device" in one_error_line(capsys, "evaluate", path, "--spills", "1")
    assert "meta device" in one_error_line(capsys, "convert", path, "-o", tmp_path / "proj")
