"""`spill-hls experiment --quick`: tables as Markdown + JSON, cells cached and resumed by hash."""

import json

from spill_hls.cli import main
from spill_hls.training.experiments import Budget, Cell, cell_key


def test_cell_key_changes_with_configuration():
    b = Budget.quick()
    assert cell_key(Cell("gru", 4, hidden=8), b) == cell_key(Cell("gru", 4, hidden=8), b)
    assert cell_key(Cell("gru", 4, hidden=8), b) != cell_key(Cell("gru", 4, hidden=16), b)
    assert cell_key(Cell("gru", 4), b) != cell_key(Cell("gru", 4, clip=3.0), b)
    assert cell_key(Cell("gru", 4), b) != cell_key(Cell("gru", 4), Budget())


def test_table1_quick_then_resume(tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["experiment", "table1", "--quick", "--max-cells", "3", "--quiet",
                 "-o", str(out)]) == 0
    partial = json.loads((out / "table1.json").read_text())
    assert sum(c is not None for c in partial["cells"]) == 3
    assert "not run" in (out / "table1.md").read_text()
    first = {p.name: p.stat().st_mtime_ns for p in (out / "cells").glob("*.json")}
    assert main(["experiment", "table1", "--quick", "--quiet", "-o", str(out)]) == 0
    md = (out / "table1.md").read_text()
    data = json.loads((out / "table1.json").read_text())
    assert "not run" not in md and "| PID+GS |" in md and "Oracle" in md
    assert all(c is not None and 0 < c["sdf_mean"] <= 1 for c in data["cells"])
    for name, mtime in first.items():                # cached cells were not redone
        assert (out / "cells" / name).stat().st_mtime_ns == mtime
    assert len(list((out / "cells").glob("*.json"))) == 8


def test_experiment_bad_arguments(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert main(["experiment", "table1", "--quick", "-o", str(tmp_path / "file")]) == 2
    assert main(["experiment", "table1", "--quick", "--eval-spills", "0"]) == 2


def test_figure1_draws_one_spill(tmp_path, capsys):
    assert main(["experiment", "figure1", "--quick", "--quiet", "-o", str(tmp_path)]) == 0
    assert (tmp_path / "figure1.png").read_bytes()[:4] == b"\x89PNG"
    info = json.loads((tmp_path / "figure1.json").read_text())
    assert info["corrected_sdf"] > 0 and info["model"] == "builtin:gru16"
