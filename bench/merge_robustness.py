"""Merge robustness tables of the same cases and evaluation spills run for different models
(`spill_hls.training.robustness.run_robustness(..., models=[...])` in separate processes, so that
a slow model does not hold up the others) into one DIR/robustness.{md,json}.

    python bench/merge_robustness.py OUT_DIR TABLE.json [TABLE.json ...] --order M1,M2,...
"""
import argparse
import json
from pathlib import Path

from spill_hls.training.robustness import robustness_markdown


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("tables", type=Path, nargs="+")
    ap.add_argument("--order", required=True, help="the models' column order, comma-separated")
    args = ap.parse_args()
    tables = [json.loads(p.read_text()) for p in args.tables]
    first = tables[0]
    cases = [r["case"] for r in first["rows"]]
    for t in tables[1:]:
        if t["eval_spills"] != first["eval_spills"] or [r["case"] for r in t["rows"]] != cases:
            raise SystemExit("the tables were not run on the same cases and evaluation spills")
    order = args.order.split(",")
    rows = []
    for i, case in enumerate(cases):
        results = {}
        for t in tables:
            results.update(t["rows"][i]["results"])
        rows.append({"case": case, "results": {m: results[m] for m in order}})
    merged = {"experiment": "robustness", "eval_spills": first["eval_spills"], "models": order,
              "rows": rows, "wall_s": round(sum(t.get("wall_s", 0.0) for t in tables), 1),
              "date": first.get("date", ""), "machine": first.get("machine", ""),
              "merged_from": [str(p) for p in args.tables]}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "robustness.md").write_text(robustness_markdown(merged))
    (args.out / "robustness.json").write_text(json.dumps(merged, indent=1) + "\n")


if __name__ == "__main__":
    main()
