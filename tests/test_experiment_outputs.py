"""experiment output files (reliability review D12, D18): a user's file at a table's path is not
overwritten without --force, and two runs on one folder both end with the complete table."""

from __future__ import annotations

import json
import subprocess
import sys

from _cli import one_error_line, run_cli


def test_user_notes_at_a_table_path_refused_without_force(capsys, tmp_path):
    """D18: `echo notes > myexp/table1.md; experiment table1 -o myexp` replaced the notes."""
    out = tmp_path / "myexp"
    out.mkdir()
    (out / "table1.md").write_text("notes")
    line = one_error_line(capsys, "experiment", "table1", "--quick", "--quiet", "--max-cells", "0", "-o", out)
    assert "--force" in line and (out / "table1.md").read_text() == "notes"
    assert not (out / "cells").exists()  # refused before any work
    assert (
        run_cli(
            capsys, "experiment", "table1", "--quick", "--quiet", "--max-cells", "0", "-o", out, "--force"
        )[0]
        == 0
    )
    assert (out / "table1.md").read_text() != "notes"
    # its own files are rewritten by the next run without --force (tables are built up over runs)
    code, _, _ = run_cli(capsys, "experiment", "table1", "--quick", "--quiet", "--max-cells", "1", "-o", out)
    assert code == 0
    assert sum(c is not None for c in json.loads((out / "table1.json").read_text())["cells"]) == 1


def test_parallel_runs_both_write_the_complete_table(copy_without):
    """D12: two runs on one folder both exited 0 with "5 of 8 cells done" (now 14 cells).

    Both start from the quick table with its four GRU/TCN+SL cells missing, so they contend for
    those: each must wait for the cells the other holds before it writes the table."""
    out = copy_without("gru-h*", "tcn-h*")
    assert len(list((out / "cells").glob("*.json"))) == 10
    cmd = [
        sys.executable,
        "-c",
        "import sys; from spill_hls.cli import main; sys.exit(main(sys.argv[1:]))",
        "experiment",
        "table1",
        "--quick",
        "--quiet",
        "-o",
        str(out),
    ]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(2)]
    errs = []
    for p in procs:
        errs.append(p.communicate(timeout=300)[1].decode())
        assert p.returncode == 0, errs[-1][-2000:]
    assert any("waiting for" in e for e in errs), errs  # they did contend: the wait was exercised
    data = json.loads((out / "table1.json").read_text())
    assert all(c is not None for c in data["cells"])
    assert "14 of 14 cells done" in (out / "table1.md").read_text()
