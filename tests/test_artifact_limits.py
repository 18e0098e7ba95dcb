"""Model files as untrusted input (reliability review D7, D15, D22): bounded before torch.load and
before a controller is built, real finite weights only, exact types, informative refusals."""

from __future__ import annotations

import json
import time
import zipfile
from pathlib import Path

import pytest
import torch
from _cli import one_error_line

from spill_hls.artifact import read_artifact, save_model
from spill_hls.controllers import GRUController, PIDController, TCNController
from spill_hls.errors import SpillHlsError


def _payload(tmp_path: Path, ctrl) -> dict:
    path = save_model(tmp_path / "base.pt", ctrl, {})
    return torch.load(path, weights_only=True)


def _saved(tmp_path: Path, payload: dict, name: str = "m.pt") -> Path:
    torch.save(payload, tmp_path / name)
    return tmp_path / name


def test_tcn_with_200000_layers_refused_fast(capsys, tmp_path):
    """D7: a 406 KB file of kernel_size 1 and 200,000 dilations took 20 s and 5.6 GB, then failed."""
    d = _payload(tmp_path, TCNController(channels=4))
    d["hyperparameters"] = {"channels": 256, "kernel_size": 1, "dilations": [1] * 200_000}
    path = _saved(tmp_path, d, "tcn_dos.pt")
    t0 = time.perf_counter()
    line = one_error_line(capsys, "evaluate", path, "--spills", "2")
    assert time.perf_counter() - t0 < 5 and "layers" in line


def test_compressed_pickle_refused_before_loading(tmp_path):
    """D7: a 318 KB zip whose deflated data.pkl held a 300 MB string loaded at 1.15 GB RSS."""
    good = save_model(tmp_path / "good.pt", PIDController(1.0, 0.2, 0.0), {})
    bomb = tmp_path / "bomb.pt"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(bomb, "w") as dst:
        for info in src.infolist():
            dst.writestr(info.filename, src.read(info), compress_type=zipfile.ZIP_DEFLATED)
    with pytest.raises(SpillHlsError, match="compressed"):
        read_artifact(bomb)


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"kind": ["gru"]}, "kind"),  # D15: TypeError unhashable type
        ({"kind": "x" * 10_000}, "kind"),
        ({"format_version": True}, "version"),  # D22: True taken as 1
        ({"clip": True}, "clip"),  # D22: True taken as 1 A
    ],
)
def test_payload_types_are_exact(capsys, tmp_path, change, needle):
    d = _payload(tmp_path, GRUController(4))
    d.update(change)
    line = one_error_line(capsys, "evaluate", _saved(tmp_path, d), "--spills", "2")
    assert needle in line and len(line) < 300


@pytest.mark.parametrize("value", [float("nan"), float("inf"), complex(1, 2)])
def test_non_finite_or_complex_weights_refused(capsys, tmp_path, value):
    """D22: NaN weights gave `"sdf_mean": NaN` (invalid JSON); complex ones were truncated."""
    d = _payload(tmp_path, GRUController(4))
    key = "head.bias"
    dtype = torch.complex64 if isinstance(value, complex) else torch.float32
    d["state_dict"][key] = torch.full_like(d["state_dict"][key], value, dtype=dtype)
    line = one_error_line(capsys, "evaluate", _saved(tmp_path, d), "--spills", "2", "--json")
    assert "head.bias" in line


def test_state_dict_mismatch_names_the_key(capsys, tmp_path):
    """D22: the line stopped at 'Error(s) in loading state_dict for GRUController:'."""
    d = _payload(tmp_path, GRUController(4))
    d["state_dict"]["head.weight"] = torch.zeros(1, 5)
    line = one_error_line(capsys, "evaluate", _saved(tmp_path, d), "--spills", "2")
    assert "head.weight" in line and "size mismatch" in line


def test_good_model_still_evaluates_to_valid_json(capsys, tmp_path):
    path = save_model(tmp_path / "ok.pt", PIDController(0.0, 0.3, 0.0), {})
    from _cli import run_cli

    code, out, _ = run_cli(capsys, "evaluate", path, "--spills", "2", "--json")
    assert code == 0 and json.loads(out)["spills"] == 2
