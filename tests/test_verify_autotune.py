"""`spill-hls autotune` on a small PID: the written config is valid for the converter, every kept
design meets the tolerance and costs no more than the start, files are not overwritten."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from spill_hls.artifact import save_model
from spill_hls.cli import main
from spill_hls.controllers import PIDController
from spill_hls.convert.precision import config_from_dict
from spill_hls.verify.autotune import autotune


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("tune") / "pid.pt"
    save_model(p, PIDController(4.0, 0.8, 2.0, clip=3.0, integral_limit=2.0))
    return p


def test_autotune_keeps_only_designs_within_tolerance(model: Path) -> None:
    r = autotune(str(model), tolerance=0.002, spills=8, step=4)
    kept = [t for t in r.trials if t.accepted]
    assert kept[0].change.startswith("start") and len(r.trials) > len(kept) >= 2
    assert all(t.loss_mean <= 0.002 for t in kept[1:])
    assert [t.cost for t in kept] == sorted((t.cost for t in kept), reverse=True)
    assert r.best == kept[-1].design
    cfg = config_from_dict(yaml.safe_load(r.yaml()))
    assert set(cfg.model) == {"weight", "state", "input", "output"}
    assert "| # | change |" in r.table()


def test_autotune_cli_writes_and_refuses_overwrite(
    model: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "hls.yaml"
    assert main(["autotune", str(model), "--spills", "4", "--step", "5", "-o", str(out)]) == 0
    assert config_from_dict(yaml.safe_load(out.read_text())) is not None
    assert "| # |" in out.with_suffix(".md").read_text()
    capsys.readouterr()
    assert main(["autotune", str(model), "--spills", "4", "-o", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
