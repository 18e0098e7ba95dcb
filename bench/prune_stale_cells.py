"""List (or delete) the cached table cells that no current key names: computed under another budget,
recipe, teacher, spill model or physics, so no experiment will read them again.

    python bench/prune_stale_cells.py bench/results/tables            # list them
    python bench/prune_stale_cells.py bench/results/tables --delete   # and remove NAME-HASH.json/.pt

Unlike bench/rekey_cells.py (which renames a cell whose budget is today's to today's key, for a
change of the key's spelling only), this never renames: a stale cell is history (git keeps it),
and the experiment retrains it under its current key.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from spill_hls.training.experiments import Budget, Cell, cell_key


def stale_cells(records: list[Path]) -> list[Path]:
    """The cell records whose file name is the current key of their cell under neither the full
    budget nor the --quick one (a --quick folder's cells are current, not stale)."""
    budgets, stale = (Budget(), Budget.quick()), []
    for path in records:
        try:
            cell = Cell(**json.loads(path.read_text())["cell"])
        except (OSError, ValueError, KeyError, TypeError) as err:
            print(f"error: {path} is not a cell record ({err})", file=sys.stderr)
            sys.exit(2)
        if all(path.name != f"{cell.name}-{cell_key(cell, b)}.json" for b in budgets):
            stale.append(path)
    return stale


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="experiment output folder (holds cells/)")
    ap.add_argument("--delete", action="store_true", help="remove the stale cells' .json and .pt")
    args = ap.parse_args()
    if not (args.folder / "cells").is_dir():
        print(f"error: {args.folder} has no cells/ folder", file=sys.stderr)
        sys.exit(2)
    records = sorted((args.folder / "cells").glob("*.json"))
    stale = stale_cells(records)
    for path in stale:
        print(path.name)
        if args.delete:
            path.unlink()
            path.with_suffix(".pt").unlink(missing_ok=True)
    print(f"{len(stale)} of {len(records)} cells stale{', deleted' if args.delete else ''}")


if __name__ == "__main__":
    main()
