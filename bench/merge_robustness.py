"""Merge robustness tables of the same evaluation spills run for different models or cases
(`spill_hls.training.robustness.run_robustness(..., models=[...], cases=[...])` in separate
processes, so that a slow model does not hold up the others) into one DIR/robustness.{md,json}:
every case of CASES, in its order, with every model of --order.

    python bench/merge_robustness.py OUT_DIR TABLE.json [TABLE.json ...] --order M1,M2,...
"""

import argparse
import json
from pathlib import Path

from spill_hls.training.robustness import CASES, robustness_markdown


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("tables", type=Path, nargs="+")
    ap.add_argument("--order", required=True, help="the models' column order, comma-separated")
    ap.add_argument("--command", default=None, help="how the tables were made, for the markdown's last line")
    args = ap.parse_args()
    tables = [json.loads(p.read_text()) for p in args.tables]
    first = tables[0]
    if any(t["eval_spills"] != first["eval_spills"] for t in tables):
        raise SystemExit("the tables were not run on the same evaluation spills")
    order = args.order.split(",")
    rows = []
    for case, _ in CASES:
        results = {}
        for t in tables:
            for row in t["rows"]:
                if row["case"] == case:
                    results.update(row["results"])
        missing = [m for m in order if m not in results]
        if missing:
            raise SystemExit(f"{case}: no result for {', '.join(missing)}")
        rows.append({"case": case, "results": {m: results[m] for m in order}})
    merged = {
        "experiment": "robustness",
        "eval_spills": first["eval_spills"],
        "models": order,
        "rows": rows,
        "wall_s": round(sum(t.get("wall_s", 0.0) for t in tables), 1),
        "date": first.get("date", ""),
        "machine": first.get("machine", ""),
        "merged_from": [str(p) for p in args.tables],
    }
    if args.command:
        merged["command"] = args.command
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "robustness.md").write_text(robustness_markdown(merged))
    (args.out / "robustness.json").write_text(json.dumps(merged, indent=1) + "\n")


if __name__ == "__main__":
    main()
