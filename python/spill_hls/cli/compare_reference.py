"""`spill-hls compare-reference`: the open-loop model beside the reference spills (Mu2e-doc-33344)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from spill_hls.errors import SpillHlsError

if TYPE_CHECKING:
    from spill_hls.sim.config import SpillConfig

LABELS = {
    "sdf": "SDF (0.1 ms bins)",
    "below_0.1": "bins < 0.1 x mean",
    "above_2": "bins > 2 x mean",
    "max_over_mean": "largest bin / mean",
    "power_60_1000Hz": "power share 60-1000 Hz",
}
PERCENT = {"below_0.1", "above_2", "power_60_1000Hz"}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "compare-reference", help="open-loop model vs the reference spills", description=__doc__
    )
    p.add_argument(
        "--spills",
        type=int,
        default=1000,
        help="open-loop spills of the evaluation set to average (default 1000)",
    )
    p.add_argument(
        "--reference-dir",
        metavar="DIR",
        help="folder with Normal.txt and "
        "Pathological.txt (default: $SPILL_HLS_REFERENCE_DIR, else "
        "../shared/reference-spills)",
    )
    p.add_argument(
        "--plant",
        metavar="SPEC",
        help="the model's machine (SpillConfig FIELD=VALUE pairs or a machine.json, as `spill-hls "
        "identify` writes from these spills) instead of the nominal one",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def compare(spills: int, reference_dir: str | Path | None = None, plant: SpillConfig | None = None) -> dict:
    """{"reference": {file: stats}, "model": {"mean": stats, "p10": ..., "p90": ...}, "spills": n},
    the model on `plant` (default the nominal machine)."""
    import numpy as np
    import torch

    from spill_hls.controllers.baselines import OpenLoop
    from spill_hls.loop import run_loop
    from spill_hls.sim import SpillBatch, SpillConfig
    from spill_hls.sim.reference import reference_stats, spill_stats
    from spill_hls.sim.sets import evaluation_seeds

    ref = reference_stats(reference_dir)
    batch = SpillBatch.draw(evaluation_seeds(spills), plant or SpillConfig(), dtype=torch.float64)
    with torch.no_grad():
        trace = run_loop(OpenLoop(), batch).intensity.numpy()
    st = spill_stats(trace)
    model = {
        q: {k: float(f(v)) for k, v in st.items()}
        for q, f in (
            ("mean", np.mean),
            ("p10", lambda v: np.percentile(v, 10)),
            ("p90", lambda v: np.percentile(v, 90)),
        )
    }
    return {"spills": spills, "reference": ref, "model": model}


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.spills <= 1000:
        raise SpillHlsError(f"--spills must be in [1, 1000] (the evaluation set), got {args.spills}")
    if args.reference_dir and not Path(args.reference_dir).is_dir():
        raise SpillHlsError(f"--reference-dir: no folder {args.reference_dir}")
    from spill_hls.sim.plant import parse_plant

    plant = parse_plant(args.plant) if args.plant is not None else None
    try:
        out = compare(args.spills, args.reference_dir, plant)
    except (FileNotFoundError, ValueError) as exc:
        raise SpillHlsError(str(exc)) from exc
    if args.json:
        print(json.dumps(out))
        return 0

    def fmt(key: str, v: float) -> str:
        return f"{100 * v:.1f} %" if key in PERCENT else f"{v:.3f}"

    names = list(out["reference"])
    head = ["statistic", *names, f"model mean ({args.spills})", "model 10-90 %"]
    rows = []
    for key, label in LABELS.items():
        m = out["model"]
        rows.append(
            [
                label,
                *(fmt(key, out["reference"][n][key]) for n in names),
                fmt(key, m["mean"][key]),
                f"{fmt(key, m['p10'][key])} .. {fmt(key, m['p90'][key])}",
            ]
        )
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    for r in [head, *rows]:
        print(
            "  ".join(
                c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths, strict=True))
            )
        )
    return 0
