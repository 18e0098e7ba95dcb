"""Re-key cached table cells whose training budget is today's but whose key is of an older scheme.

    python bench/rekey_cells.py bench/results/tables [--dry-run]

A cell's file name holds a digest of its configuration (`experiments.cell_key`). When the digest's
*recipe* changes (which fields it covers, how it spells them) but a cell's recorded budget equals
the budget the current code would use for it, the cell is still valid and only its name is stale:
this renames NAME-OLD.json/.pt to NAME-NEW.json/.pt and updates the record's "key". A cell whose
recorded budget differs is left alone (it will be retrained). The physics must be checked
separately (bench/results/tables/README.md says how it was for the committed cells).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

from spill_hls.training.experiments import Budget, Cell, cell_key


def same_budget(recorded: dict, cell: Cell, budget: Budget) -> bool:
    """The recorded budget trains this cell exactly as `budget` would (learning rate in effect:
    records older than the wide-GRU rule hold no sl_lr_width, and their sl_lr was the rate used)."""
    today = json.loads(json.dumps(budget.fields_for(cell.method)))
    if "sl_lr" in today:
        width = recorded.get("sl_lr_width")
        used = (
            recorded["sl_lr"]
            if width is None
            else Budget(sl_lr=recorded["sl_lr"], sl_lr_width=width).lr_for(cell)
        )
        if used != budget.lr_for(cell):
            return False
        today = {k: v for k, v in today.items() if k != "sl_lr_width"}
        recorded = {k: v for k, v in recorded.items() if k != "sl_lr_width"}
    return recorded == today


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="experiment output folder (holds cells/)")
    ap.add_argument("--dry-run", action="store_true")
    args = ap.parse_args()
    budget = Budget()
    renamed = kept = stale = 0
    for path in sorted((args.folder / "cells").glob("*.json")):
        rec = json.loads(path.read_text())
        cell = Cell(**rec["cell"])
        if not same_budget(rec["budget"], cell, budget):
            print(f"{path.name}: budget differs from today's, left alone")
            stale += 1
            continue
        new = cell_key(cell, budget)
        if rec["key"] == new:
            kept += 1
            continue
        target = path.with_name(f"{cell.name}-{new}.json")
        print(f"{path.name} -> {target.name}")
        renamed += 1
        if args.dry_run:
            continue
        old_model = path.with_suffix(".pt")
        rec["key"], rec["model"] = new, target.with_suffix(".pt").name
        target.write_text(json.dumps(rec, indent=1))
        if old_model.exists():
            old_model.rename(target.with_suffix(".pt"))
        path.unlink()
    print(
        f"{renamed} renamed, {kept} already current, {stale} left alone ({asdict(budget)['eval_spills']} "
        f"evaluation spills)"
    )


if __name__ == "__main__":
    main()
