"""experiment --ray: the missing cells computed as tasks on a local Ray, stored by the driver."""

from __future__ import annotations

import json

import pytest

from spill_hls.training.experiments import Budget, Cell, CellCache, compute_cell, run_experiment
from spill_hls.training.ray_sweep import missing_cells


def test_missing_cells_lists_what_the_cache_lacks_and_writes_nothing(tmp_path) -> None:
    cells = missing_cells("table1", tmp_path, Budget.quick(), True)
    assert cells and len(set(cells)) == len(cells)
    assert not any(tmp_path.iterdir())


def test_quick_table_on_a_local_ray_equals_the_local_run(tmp_path) -> None:
    pytest.importorskip("ray")
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        written = run_experiment("table1", tmp_path / "r", quick=True, max_cells=2, progress=False, ray="")
    finally:
        ray.shutdown()
    table = json.loads(written[1].read_text())
    done = [c for c in table["cells"] if c is not None]
    assert len(done) == 2  # --max-cells bounds the Ray work too
    cache = CellCache(tmp_path / "r", Budget.quick(), "cpu", False, None)
    for rec in done:
        cell = Cell(**rec["cell"])
        assert cache.path(cell).is_file() and cache.path(cell).with_suffix(".pt").is_file()
        local, _ = compute_cell(cell, Budget.quick(), "cpu", False, cache.path(cell).stem)
        stored = json.loads(cache.path(cell).read_text())
        assert local["per_spill_sdf"] == stored["per_spill_sdf"]  # same result as training here


def test_ray_missing_is_one_line(tmp_path, monkeypatch, capsys) -> None:
    from spill_hls.cli import main

    monkeypatch.setitem(__import__("sys").modules, "ray", None)  # import ray -> ImportError
    assert main(["experiment", "table1", "--quick", "--ray", "--quiet", "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "spill-hls[ray]"' in err
