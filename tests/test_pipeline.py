"""The whole pipeline from the command line (issue 5's acceptance path): a freshly trained GRU, TCN and
PID, and the shipped default model, go through `spill-hls train` -> `convert` -> the project's own
cmake build and ctest -> `spill-hls verify`, which must find the csim bit-exact and pass.

test_convert.py and test_verify.py check the converter and the verifier on hand-made controllers
through the Python API; this file checks that trained models, as the CLI writes them, make it through
every stage. Training is tiny (2 spills, 2 Adam steps) but runs real steps through the spill model."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest
import torch

from spill_hls.cli import main

pytestmark = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("ctest") is None or shutil.which("g++") is None,
    reason="cmake, ctest and g++ build and test the csim",
)

SMALL = ["--train-spills", "2", "--steps", "2", "--batch", "2", "--quiet"]
TRAIN = {  # case -> `spill-hls train` arguments (None: `convert -o DIR` with no model, the shipped default)
    "gru": ["train", "gru", "--hidden", "4", *SMALL],
    "tcn": ["train", "tcn", "--hidden", "4", *SMALL],
    "pid": ["train", "pid-grid", "--train-spills", "2"],
    "shipped": None,
}
KIND = {"gru": "gru", "tcn": "tcn", "pid": "pid", "shipped": "gru"}


@dataclass
class Pipeline:
    case: str
    model: Path | None  # the trained model file; None for the shipped default
    project: Path
    ctest: subprocess.CompletedProcess


def _cmake_build_and_ctest(project: Path) -> subprocess.CompletedProcess:
    """The build the project's README and `convert` print: cmake configure, build, ctest."""
    build = project / "build"
    for cmd in (["cmake", "-S", str(project), "-B", str(build)], ["cmake", "--build", str(build), "-j2"]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, (cmd, r.stdout[-2000:], r.stderr[-2000:])
    return subprocess.run(
        ["ctest", "--test-dir", str(build), "--output-on-failure"], capture_output=True, text=True
    )


@pytest.fixture(scope="module", params=list(TRAIN))
def pipeline(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Pipeline:
    """Train (CLI) into a fresh folder, convert (CLI) it into a project, build it and run its ctest."""
    case = request.param
    root = tmp_path_factory.mktemp(f"pipeline-{case}")
    project = root / "hls"
    if TRAIN[case] is None:
        model = None
        assert main(["convert", "builtin:gru16", "-o", str(project)]) == 0
    else:
        model = root / "model.pt"
        assert main([*TRAIN[case], "-o", str(model)]) == 0
        assert main(["convert", str(model), "-o", str(project)]) == 0
    return Pipeline(case, model, project, _cmake_build_and_ctest(project))


def test_trained_model_converts_and_its_ctest_passes(pipeline: Pipeline) -> None:
    assert pipeline.ctest.returncode == 0, pipeline.ctest.stdout + pipeline.ctest.stderr
    assert "100% tests passed" in pipeline.ctest.stdout
    source = json.loads((pipeline.project / "ir.json").read_text())["source"]
    assert source["kind"] == KIND[pipeline.case]
    if pipeline.model is None:  # `convert -o DIR` alone takes the shipped GRU-16
        assert source["model"] == "builtin:gru16"
        assert source["hyperparameters"]["hidden"] == 16
        return
    # The project records (and keeps a copy of) exactly the file `train` wrote, trained for real.
    sha = hashlib.sha256(pipeline.model.read_bytes()).hexdigest()
    assert source["sha256"] == sha
    assert hashlib.sha256((pipeline.project / "model.pt").read_bytes()).hexdigest() == sha
    provenance = torch.load(pipeline.model, weights_only=True)["provenance"]
    assert provenance["command"].startswith("spill-hls train")
    assert provenance["train_spills"] == 2
    if pipeline.case != "pid":
        assert provenance["steps_run"] == 2 and provenance["skipped_nonfinite_steps"] == 0


def test_verify_finds_the_csim_bit_exact_and_passes(
    pipeline: Pipeline, capsys: pytest.CaptureFixture
) -> None:
    capsys.readouterr()
    # 50 spills: over 5 the mean SDF loss is one spill whose loop a rounding moves (builtin:gru16:
    # -0.0051 over 5 spills, -0.0019 over 20, -0.0001 over 50)
    rc = main(["verify", str(pipeline.project), "--spills", "50", "--csim-spills", "3", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0, out["failures"]
    assert out["bit_exact"] is True and out["csim_mismatches"] == 0
    assert out["spills"] == 50 and out["csim_spills"] == 3
    assert out["passed"] is True and out["failures"] == []
    assert abs(out["sdf_loss_mean"]) <= out["tolerance"]
    assert out["latency_us"] < out["budget_us"]
