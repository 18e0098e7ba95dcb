"""`experiment ... --ray [ADDRESS]`: the cells of a table as Ray tasks, on this machine or a cluster.

The experiment is first walked with a cache that only records the cells it lacks; those are
computed as Ray tasks (`compute_cell`, one CPU each) and stored by this process, the only writer
of the cell cache, so no file locks are needed and the workers need no shared file system; then
the experiment is built from the complete cache exactly as without Ray. Ray is an optional extra
(`pip install "spill-hls[ray]"`).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Any

import torch

from spill_hls.errors import SpillHlsError
from spill_hls.training.experiments import EXPERIMENTS, Budget, Cell, CellCache, compute_cell, read_cell


class _Recorder(CellCache):
    """A cache that answers from disk and notes the cells it does not have (trains nothing)."""

    def __init__(self, cells_dir: Path, budget: Budget) -> None:
        super().__init__(cells_dir.parent, budget, torch.device("cpu"), False, None)
        self.missing: list[Cell] = []

    def get(self, cell: Cell) -> dict[str, Any] | None:
        if self.path(cell).is_file():
            record = read_cell(self.path(cell), cell)  # a corrupt file counts as missing (M10)
            if record is not None:
                return record
        if cell not in self.missing:
            self.missing.append(cell)
        return None


def missing_cells(name: str, root: Path, budget: Budget, quick: bool) -> list[Cell]:
    """The cells experiment `name` needs that DIR/cells does not hold yet, in its order."""
    recorder = _Recorder(root / "cells", budget)
    with tempfile.TemporaryDirectory() as scratch:  # the walk's tables are thrown away
        EXPERIMENTS[name](Path(scratch), recorder, quick)
    return recorder.missing


def _ray():
    try:
        import ray
    except ImportError:
        raise SpillHlsError('--ray needs Ray: pip install "spill-hls[ray]"') from None
    return ray


def compute_on_ray(
    cells: list[Cell],
    cache: CellCache,
    address: str | None,
    *,
    num_cpus: int | None = None,
    progress: bool = True,
) -> int:
    """Compute `cells` as Ray tasks and store each in `cache` as it lands; returns how many."""
    if not cells:
        return 0
    ray = _ray()
    started = not ray.is_initialized()
    if started:
        kwargs: dict[str, Any] = {"address": address} if address else {"num_cpus": num_cpus}
        ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
    try:
        task = ray.remote(num_cpus=1)(compute_cell)
        device = str(cache.device)
        pending = {task.remote(c, cache.budget, device, False, cache.path(c).stem): c for c in cells}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            cell = pending.pop(done[0])
            record, model = ray.get(done[0])
            cache.store(cell, record, model)
            if progress:
                print(f"{cell.name}: {record['sdf_mean']:.3f} (Ray, {len(pending)} left)", file=sys.stderr)
    finally:
        if started:
            ray.shutdown()
    return len(cells)
