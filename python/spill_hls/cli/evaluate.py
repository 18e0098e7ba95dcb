"""`spill-hls evaluate MODEL`: mean +- std SDF on the evaluation set, beside the open loop."""

from __future__ import annotations

import argparse
import json

from spill_hls.errors import SpillHlsError
from spill_hls.outputs import check_output_file


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate", help="SDF of a model on the 1000-spill evaluation set", description=__doc__
    )
    p.add_argument("model", help="model file, or builtin:NAME (see `spill-hls models`)")
    p.add_argument("--spills", type=int, default=1000, help="first N evaluation spills (1000)")
    p.add_argument(
        "--plant",
        metavar="SPEC",
        help="evaluate on this machine (SpillConfig FIELD=VALUE pairs or a machine.json) instead of "
        "the model's nominal one; the controller keeps assuming the machine it was built for",
    )
    p.add_argument("--plot", default=None, help="write Figure 2 (SDF before vs after) as PNG")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    p.add_argument("--force", action="store_true", help="overwrite the --plot file")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.spills <= 1000:
        raise SpillHlsError(f"--spills must be in [1, 1000] (the evaluation set), got {args.spills}")
    if args.plot is not None:  # before the evaluation, not after it
        check_output_file(args.plot, args.force, (".png",), option="--plot")
    from spill_hls.sim.plant import parse_plant

    plant = parse_plant(args.plant) if args.plant is not None else None
    import torch

    from spill_hls.artifact import load_model_with_payload
    from spill_hls.controllers.observer import lift_strict
    from spill_hls.training.common import resolve_device, tune_threads
    from spill_hls.training.evaluate import evaluate

    controller, payload = load_model_with_payload(args.model)
    if plant is not None:
        lift_strict(controller)
    tune_threads()
    result = evaluate(controller, args.spills, plant, device=resolve_device(args.device))
    bad = int((~torch.isfinite(result.sdf)).sum())
    if bad:  # finite weights can still overflow float32: no SDF, and no NaN in --json (M14)
        raise SpillHlsError(
            f"{args.model}: its actions are not finite (NaN or infinite) on {bad} of {args.spills} "
            "spills; the model's arithmetic overflows float32"
        )
    summary = dict(
        result.summary(), model=str(args.model), kind=payload["kind"], parameters=controller.parameter_count()
    )
    if args.plant is not None:
        summary["plant"] = args.plant
    if args.plot is not None:
        from spill_hls.training.plots import sdf_scatter

        sdf_scatter(
            args.plot,
            result.open_loop_sdf,
            {controller.summary(): result.sdf},
            title=f"{args.model}: {args.spills} evaluation spills",
        )
        summary["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(summary, indent=2, allow_nan=False))
        return 0
    print(controller.summary())
    print(
        f"SDF on {summary['spills']} evaluation spills: {summary['sdf_mean']:.3f} +- "
        f"{summary['sdf_std']:.3f}   (open loop {summary['open_loop_sdf_mean']:.3f} +- "
        f"{summary['open_loop_sdf_std']:.3f})"
    )
    if args.plot is not None:
        print(f"wrote {args.plot}")
    return 0
