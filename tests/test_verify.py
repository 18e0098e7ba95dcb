"""`spill-hls verify` on a small project: the JSON keys, the report files, a failing check gives exit
status 1 (a stale project whose firmware no longer matches its IR), user errors give status 2."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from spill_hls.artifact import save_model
from spill_hls.cli import main
from spill_hls.controllers import PIDController
from spill_hls.convert.api import convert

pytestmark = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None, reason="cmake and g++ build the csim"
)

KEYS = {
    "bit_exact",
    "sdf_float_mean",
    "sdf_fixed_mean",
    "sdf_loss_mean",
    "sdf_loss_max",
    "latency_cycles",
    "latency_us",
    "budget_us",
    "dsp",
    "lut",
    "ff",
    "bram",
    "overflows",
}


@pytest.fixture(scope="module")
def project(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("verify")
    save_model(root / "pid.pt", PIDController(4.0, 0.8, 2.0, clip=3.0, integral_limit=2.0))
    convert(root / "pid.pt", root / "pid")
    return root / "pid"


def test_verify_json_and_report(project: Path, capsys: pytest.CaptureFixture) -> None:
    rc = main(["verify", str(project), "--spills", "30", "--csim-spills", "20", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0, out["failures"]
    assert KEYS <= set(out)
    assert out["bit_exact"] is True and out["csim_spills"] == 20 and out["spills"] == 30
    assert abs(out["sdf_loss_mean"]) < 0.005 and out["sdf_loss_max"] >= out["sdf_loss_mean"]
    assert out["budget_us"] == 100.0 and out["latency_us"] < out["budget_us"]
    for f in ("verify_report.md", "verify_report.json", "verify_sdf.png", "verify_worst_spill.png"):
        assert (project / f).stat().st_size > 0
    assert "bit-exact" in (project / "verify_report.md").read_text()


def test_verify_fails_on_a_stale_project(
    project: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    stale = tmp_path / "stale"
    shutil.copytree(project, stale, symlinks=True)
    weights = stale / "firmware" / "weights.h"
    raw = json.loads((stale / "ir.json").read_text())["layers"][0]["gains"]["raw"]
    row = "    " + ", ".join(map(str, raw)) + ","
    assert row in weights.read_text()
    raw[0] += 37  # the firmware no longer matches the IR (and its model)
    weights.write_text(weights.read_text().replace(row, "    " + ", ".join(map(str, raw)) + ","))
    rc = main(["verify", str(stale), "--spills", "5", "--csim-spills", "5"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "NOT bit-exact" in out and "first at spill 0, step" in out and "FAIL" in out


def test_verify_refuses_user_errors(project: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["verify", str(tmp_path / "nothing")]) == 2
    assert capsys.readouterr().err.startswith("error: ")
    assert main(["verify", str(project), "--spills", "0"]) == 2
    orphan = tmp_path / "orphan"
    shutil.copytree(project, orphan, symlinks=True)
    ir = json.loads((orphan / "ir.json").read_text())
    ir["source"]["model"] = str(tmp_path / "gone.pt")
    (orphan / "ir.json").write_text(json.dumps(ir))
    # The project's own copy of the model stands in for a source that moved away ...
    assert main(["verify", str(orphan), "--spills", "2", "--csim-spills", "0", "--json"]) == 0
    capsys.readouterr()
    # ... and without it the float reference is missing: one clear line.
    (orphan / "model.pt").unlink()
    assert main(["verify", str(orphan), "--spills", "2", "--csim-spills", "0"]) == 2
    assert "not found" in capsys.readouterr().err
