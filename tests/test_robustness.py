"""experiment robustness: every case changes the machine, every controller runs on every case."""

from __future__ import annotations

import json

from spill_hls.artifact import save_model
from spill_hls.controllers import HarmonicObserver, ObserverParams
from spill_hls.sim import SpillConfig
from spill_hls.training.robustness import CASES, run_robustness


def test_each_case_changes_one_thing() -> None:
    base = SpillConfig()
    changed = [change(base) for _, change in CASES]
    assert changed[0] == base and all(c != base for c in changed[1:])
    mains = dict(CASES)["mains +0.5 Hz"](base)
    assert mains.harmonics[0] == 60.5 and abs(mains.harmonics[-1] - 720 * 60.5 / 60) < 1e-9
    assert dict(CASES)["latency 3 cycles (2 assumed)"](base).latency == 3
    assert 90.0 in dict(CASES)["unmodelled 90 Hz line"](base).harmonics


def test_robustness_table_runs_the_models_on_every_case(tmp_path) -> None:
    obs = save_model(tmp_path / "obs.pt", HarmonicObserver(params=ObserverParams(bank=1)))
    written = run_robustness(tmp_path / "out", 3, models=["builtin:pid", str(obs)], progress=False)
    table = json.loads((tmp_path / "out" / "robustness.json").read_text())
    assert [r["case"] for r in table["rows"]] == [label for label, _ in CASES]
    for row in table["rows"]:
        assert set(row["results"]) == {"builtin:pid", str(obs)}
        assert all(0.0 < r["sdf_mean"] <= 1.0 for r in row["results"].values())
    pid = {r["case"]: r["results"]["builtin:pid"]["sdf_mean"] for r in table["rows"]}
    assert pid["latency 3 cycles (2 assumed)"] != pid["nominal"]  # the spills are the changed machine's
    md = written[0].read_text()
    assert "| latency 3 cycles (2 assumed) |" in md and "**" in md
    assert "| worst mismatch |" in md and "| mismatches below the PID | 0 |" in md  # the PID's own column
    assert table["wall_s"] >= 0 and "torch" in table["machine"]
