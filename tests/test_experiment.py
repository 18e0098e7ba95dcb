"""`spill-hls experiment --quick`: tables as Markdown + JSON, cells cached and resumed by hash."""

import json
import os
import platform
import subprocess
import sys
from collections import Counter
from dataclasses import replace

import pytest

from spill_hls.cli import main
from spill_hls.training.experiments import DISTILLED, Budget, Cell, CellLock, cell_key
from spill_hls.training.ray_sweep import missing_cells


def test_cell_key_changes_with_configuration():
    b = Budget.quick()
    assert cell_key(Cell("gru", 4, hidden=8), b) == cell_key(Cell("gru", 4, hidden=8), b)
    assert cell_key(Cell("gru", 4, hidden=8), b) != cell_key(Cell("gru", 4, hidden=16), b)
    assert cell_key(Cell("gru", 4), b) != cell_key(Cell("gru", 4, clip=3.0), b)
    assert cell_key(Cell("gru", 4), b) != cell_key(Cell("gru", 4), Budget())
    assert cell_key(Cell("gru", 4), b) != cell_key(Cell("gru", 4), replace(b, sl_loss="sl"))


def test_cell_key_covers_only_the_methods_budget():
    b = Budget.quick()
    other_sl = replace(b, sl_steps=7, sl_lr=0.5, sl_loss="sl", sl_batch=9)
    for method in ("pid-grid", "pid-gd"):
        assert cell_key(Cell(method, 4), b) == cell_key(Cell(method, 4), other_sl)
    assert cell_key(Cell("pid-grid", 4), b) == cell_key(Cell("pid-grid", 4), replace(b, gd_steps=9))
    assert cell_key(Cell("pid-gd", 4), b) != cell_key(Cell("pid-gd", 4), replace(b, gd_steps=9))
    assert cell_key(Cell("tcn", 4), b) == cell_key(Cell("tcn", 4), replace(b, gd_batch=9))
    assert cell_key(Cell("tcn", 4), b) != cell_key(Cell("tcn", 4), other_sl)
    small, large = Cell("gru", 3), Cell("gru", 300)  # a batch beyond the set is the whole set
    assert cell_key(small, replace(b, sl_batch=8)) == cell_key(small, replace(b, sl_batch=16))
    assert cell_key(large, replace(b, sl_batch=8)) != cell_key(large, replace(b, sl_batch=16))
    for method in ("pid-grid", "pid-gd", "gru"):  # every method is evaluated on eval_spills
        assert cell_key(Cell(method, 4), b) != cell_key(Cell(method, 4), replace(b, eval_spills=9))


def test_wide_grus_get_a_lower_rate_and_keys_follow_the_rate_in_effect():
    b = Budget.quick()
    assert b.lr_for(Cell("gru", 4, hidden=16)) == b.sl_lr == b.lr_for(Cell("tcn", 4, hidden=64))
    assert b.lr_for(Cell("gru", 4, hidden=64)) == pytest.approx(b.sl_lr / 2)
    narrow, wide = Cell("gru", 4, hidden=16), Cell("gru", 4, hidden=64)
    assert cell_key(narrow, b) == cell_key(narrow, replace(b, sl_lr_width=32))
    assert cell_key(wide, b) != cell_key(wide, replace(b, sl_lr_width=32))


def test_cell_lock_is_exclusive_and_taken_over_from_a_dead_process(tmp_path):
    path = tmp_path / "cell.lock"
    first, second = CellLock(path), CellLock(path)
    assert first.acquire() and not second.acquire()  # held by this (live) process
    first.release()
    assert not path.exists() and second.acquire()
    second.release()
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True, check=True
    ).stdout.strip()
    path.write_text(f"{platform.node()} {dead}\n")  # left behind by a finished process
    assert CellLock(path).acquire()
    assert path.read_text().split() == [platform.node(), str(os.getpid())]
    path.write_text("another-host 1\n")  # another machine's: cannot tell, respect it
    assert not CellLock(path).acquire()


def test_a_locked_cell_is_left_to_the_run_that_holds_it(copy_without, capsys):
    busy = Cell("gru", 2, hidden=8)
    stem = f"{busy.name}-{cell_key(busy, Budget.quick())}"
    out = copy_without(f"{stem}.json")  # every other cell cached: only the locked one is at stake
    lock = out / "cells" / f"{stem}.lock"
    lock.write_text("another-host 1\n")
    assert main(["experiment", "table1", "--quick", "--quiet", "-o", str(out)]) == 0
    data = json.loads((out / "table1.json").read_text())
    assert sum(c is None for c in data["cells"]) == 1 and lock.exists()
    err = capsys.readouterr().err
    assert f"{busy.name}: left to the run that holds" in err
    assert "waiting for 1 cell(s) other runs are training" in err  # said even under --quiet


def test_table1_resumes_from_its_cache_and_max_cells_bounds_what_it_trains(copy_without):
    out = copy_without("pid-grid-*", "pid-gd-n2-*")  # three cheap cells to train, 11 cached
    assert len(list((out / "cells").glob("*.json"))) == 11
    assert main(["experiment", "table1", "--quick", "--max-cells", "1", "--quiet", "-o", str(out)]) == 0
    partial = json.loads((out / "table1.json").read_text())
    assert sum(c is not None for c in partial["cells"]) == 12  # one new cell, no more
    assert "not run" in (out / "table1.md").read_text()
    first = {p.name: p.stat().st_mtime_ns for p in (out / "cells").glob("*.json")}
    assert main(["experiment", "table1", "--quick", "--quiet", "-o", str(out)]) == 0
    md = (out / "table1.md").read_text()
    data = json.loads((out / "table1.json").read_text())
    assert "not run" not in md and "| PID+GS |" in md and "| Observer |" in md and "Oracle" in md
    assert "| GRU, distilled |" in md and "| TCN, distilled |" in md
    assert all(c is not None and 0 < c["sdf_mean"] <= 1 for c in data["cells"])
    for name, mtime in first.items():  # cached cells were not redone
        assert (out / "cells" / name).stat().st_mtime_ns == mtime
    assert len(list((out / "cells").glob("*.json"))) == 14  # 7 methods x 2 sizes


def test_seeds_train_the_seeded_cells_again_and_the_table_gives_their_range(copy_without):
    """--seeds 2: a second GRU/TCN/PID+GD cell per column (the grid and the observer once)."""
    out = copy_without()
    one = {p.name for p in (out / "cells").glob("*.json")}
    assert main(["experiment", "table1", "--quick", "--seeds", "2", "--quiet", "-o", str(out)]) == 0
    two = {p.name for p in (out / "cells").glob("*.json")}
    assert one < two and len(two - one) == 10 and all("-s1-" in n for n in two - one)
    rows: dict[str, str] = {}  # the first table is ours (then the paper's)
    for line in (out / "table1.md").read_text().splitlines():
        if line.startswith("| "):
            rows.setdefault(line.split("|")[1].strip(), line)
    assert "(seeds " in rows["GRU+SL"] and "(seeds " not in rows["PID+GS"]
    assert "2 training seeds per" in (out / "table1.md").read_text()
    assert main(["experiment", "table1", "--quick", "--seeds", "0", "-o", str(out)]) == 2


def test_tables_2_3_and_figure2_have_their_rows_and_share_table1s_cells(copy_without, tmp_path):
    """Every learned recipe is a row of tables 2 and 3 (the distilled ones beside the through-loop
    ones) and figure 2 shows the observer and the distilled networks; written from the cache alone
    (--max-cells 0), table 3 reuses table 1's GRU cells of its width and says "not run" for the
    rest."""
    methods = {
        name: Counter(c.method for c in missing_cells(name, tmp_path / "none", Budget.quick(), True))
        for name in ("table2", "table3", "figure2")
    }
    assert methods["table2"] == {m: 3 for m in ("pid-grid", "pid-gd", "observer", "gru", "tcn", *DISTILLED)}
    assert methods["table3"] == {"gru": 4, "gru-distill": 4, "pid-grid": 2, "observer": 2}
    assert set(methods["figure2"]) == {"pid-grid", "pid-gd", "observer", "gru", "tcn", *DISTILLED}
    out = copy_without()
    assert main(["experiment", "table3", "--quick", "--max-cells", "0", "--quiet", "-o", str(out)]) == 0
    rows = {
        line.split("|")[1].strip(): line
        for line in (out / "table3.md").read_text().splitlines()[:12]
        if line.startswith("| ")
    }
    assert "not run" not in rows["0.65K (H=8)"] and "not run" not in rows["0.65K (H=8), distilled"]
    assert rows["0.18K (H=4)"].count("not run") == 2 and rows["0.18K (H=4), distilled"].count("not run") == 2


def test_experiment_bad_arguments(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert main(["experiment", "table1", "--quick", "-o", str(tmp_path / "file")]) == 2
    assert main(["experiment", "table1", "--quick", "--eval-spills", "0"]) == 2


def test_figure1_draws_one_spill(tmp_path, capsys):
    assert main(["experiment", "figure1", "--quick", "--quiet", "-o", str(tmp_path)]) == 0
    assert (tmp_path / "figure1.png").read_bytes()[:4] == b"\x89PNG"
    info = json.loads((tmp_path / "figure1.json").read_text())
    assert info["corrected_sdf"] > 0 and info["model"] == "builtin:gru16"


def test_a_distilled_cell_key_covers_the_recipe_and_the_teachers_bytes(monkeypatch, tmp_path):
    """A new DistillConfig default or a retrained builtin:observer must not reuse cached cells."""
    from spill_hls.training import experiments

    cell, budget = Cell("gru-distill", 2, hidden=4), Budget.quick()
    key = cell_key(cell, budget)
    assert cell_key(Cell("gru", 2, hidden=4), budget) != key
    recipe = experiments.distill_config
    monkeypatch.setattr(experiments, "distill_config", lambda c, b: replace(recipe(c, b), lr=1e-4))
    assert cell_key(cell, budget) != key
    monkeypatch.setattr(experiments, "distill_config", recipe)
    assert cell_key(cell, budget) == key
    other = tmp_path / "observer.pt"
    other.write_bytes(experiments.resolve_model_path("builtin:observer").read_bytes() + b"\0")
    monkeypatch.setattr(experiments, "resolve_model_path", lambda spec: other)
    assert cell_key(cell, budget) != key
