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
from pathlib import Path

from spill_hls.training.experiments import Budget, Cell, cell_key


def stale_cells(folder: Path) -> list[Path]:
    """The cell records in folder/cells whose file name is not the current key of their cell."""
    budget, stale = Budget(), []
    for path in sorted((folder / "cells").glob("*.json")):
        cell = Cell(**json.loads(path.read_text())["cell"])
        if path.name != f"{cell.name}-{cell_key(cell, budget)}.json":
            stale.append(path)
    return stale


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="experiment output folder (holds cells/)")
    ap.add_argument("--delete", action="store_true", help="remove the stale cells' .json and .pt")
    args = ap.parse_args()
    stale = stale_cells(args.folder)
    for path in stale:
        print(path.name)
        if args.delete:
            path.unlink()
            path.with_suffix(".pt").unlink(missing_ok=True)
    total = len(list((args.folder / "cells").glob("*.json"))) + (len(stale) if args.delete else 0)
    print(f"{len(stale)} of {total} cells stale{', deleted' if args.delete else ''}")


if __name__ == "__main__":
    main()
