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
    assert all(abs(t.loss_mean) <= 0.002 for t in kept[1:])  # either way, as verify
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


def test_autotune_starts_from_the_models_own_config(tmp_path: Path) -> None:
    """A model that ships NAME.hls.yaml (what `convert` takes) is tuned from it: its integer bits,
    table ranges and per-layer settings are kept, only fraction bits and table sizes shrink;
    --config names another start."""
    import torch

    from spill_hls.controllers import GRUController

    torch.manual_seed(0)
    model = save_model(tmp_path / "g.pt", GRUController(3, clip=5.0))
    side = {
        "Model": {
            "Precision": {"default": "ap_fixed<22,8,AP_RND,AP_SAT>"},
            "Tables": {"tanh": {"Size": 2048, "Range": 2}},
        },
        "LayerName": {"head": {"ReuseFactor": 2}},
    }
    (tmp_path / "g.hls.yaml").write_text(yaml.safe_dump(side))
    r = autotune(str(model), tolerance=1.0, spills=2, step=6)
    assert r.trials[0].change == "start (g.hls.yaml)"
    start = config_from_dict(r.trials[0].design.config())
    assert str(start.precision_for(None, "weight")) == "ap_fixed<22,8,AP_RND,AP_SAT>"
    best = yaml.safe_load(r.yaml())
    assert best["LayerName"] == {"head": {"ReuseFactor": 2}}
    assert best["Model"]["Tables"]["tanh"]["Range"] == 2 and best["Model"]["Tables"]["tanh"]["Size"] < 2048
    weight = config_from_dict(best).precision_for(None, "weight")
    assert weight.integer == 8 and weight.frac < 14  # fraction bits dropped from the start's 14
    other = autotune(
        str(model),
        tolerance=1.0,
        spills=2,
        step=6,
        config=_write(tmp_path / "none.yaml", 'Model: {Precision: "ap_fixed<16,6,AP_RND,AP_SAT>"}'),
    )
    assert other.trials[0].change == "start (none.yaml)"


def test_autotune_keeps_an_ac_fixed_start_in_its_family(model: Path, tmp_path: Path) -> None:
    """A start config written in ac_fixed (an Intel project's) is tuned in ac_fixed: mixing the
    families is refused by the converter."""
    side = _write(tmp_path / "ac.yaml", 'Model: {Precision: {default: "ac_fixed<20,8,true,AC_RND,AC_SAT>"}}')
    r = autotune(str(model), tolerance=1.0, spills=2, step=6, config=side)
    precisions = yaml.safe_load(r.yaml())["Model"]["Precision"]
    assert all(v.startswith("ac_fixed<") for v in precisions.values()), precisions
    assert precisions["weight"] != "ac_fixed<20,8,true,AC_RND,AC_SAT>"  # the search moved it


def _write(path: Path, text: str) -> Path:
    path.write_text(text + "\n")
    return path
