"""`spill-hls simulate`: run spills of the model open loop, with the oracle or a controller; print
their SDF."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from spill_hls.errors import SpillHlsError
from spill_hls.outputs import check_output_file

CONTROLLERS = ("none", "oracle")
#: Spills run at once: --spills beyond it run in chunks, so memory stays that of CHUNK spills
#: (about 1 GB for the largest controller) up to the 100,000 allowed (M15: 97 GB projected).
CHUNK = 1000


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("simulate", help="simulate spills and print their SDF", description=__doc__)
    p.add_argument("--spills", type=int, default=100, help="number of spills (default 100)")
    p.add_argument(
        "--seed",
        type=int,
        default=1_000_000,
        help="seed of the first spill; spills are SEED..SEED+N-1 (default 1000000, the evaluation set)",
    )
    p.add_argument(
        "--controller", default="none", help="none (open loop), oracle, or a model file / builtin:NAME"
    )
    p.add_argument(
        "--plant",
        metavar="SPEC",
        help="the machine the spills run on, if not the model's nominal one: SpillConfig FIELD=VALUE "
        "pairs ('latency=3 ripple_amp=1.5 harmonics=60,90,120') or a machine.json",
    )
    p.add_argument("--record", metavar="LOG.h5", help="write the spills to an HDF5 spill log")
    p.add_argument("--append", action="store_true", help="add the spills to an existing --record log")
    p.add_argument("--plot", metavar="FILE.png", help="draw Figure 1 for the first spill")
    p.add_argument("--force", action="store_true", help="overwrite the --plot file")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--dtype", default="float32", help="float32 or float64")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def _check(args: argparse.Namespace) -> None:
    if not 1 <= args.spills <= 100_000:
        raise SpillHlsError(f"--spills must be in [1, 100000], got {args.spills}")
    if not 0 <= args.seed <= 2**63 - 1 - args.spills:
        raise SpillHlsError(f"--seed must be a non-negative integer, got {args.seed}")
    if args.controller not in CONTROLLERS:
        from spill_hls.artifact import resolve_model_path

        try:
            resolve_model_path(args.controller)
        except SpillHlsError as exc:
            raise SpillHlsError(f"--controller must be none, oracle or a model: {exc}") from None
    if args.device not in ("cpu", "cuda"):
        raise SpillHlsError(f"--device must be cpu or cuda, got {args.device!r}")
    import torch

    if args.device == "cuda" and not torch.cuda.is_available():
        raise SpillHlsError("--device cuda: no CUDA device is available here")
    if args.dtype not in ("float32", "float64"):
        raise SpillHlsError(f"--dtype must be float32 or float64, got {args.dtype!r}")
    from spill_hls.sim.plant import parse_plant

    args.plant_config = parse_plant(args.plant)
    if args.append and not args.record:
        raise SpillHlsError("--append needs --record LOG.h5")
    if args.record:
        if Path(args.record).suffix.lower() not in (".h5", ".hdf5"):
            raise SpillHlsError(f"--record must name a .h5 file, got {args.record!r}")
        if Path(args.record).is_symlink():  # refused before the run, not after it (M7)
            raise SpillHlsError(f"{args.record} is a symbolic link; name the file itself")
        if Path(args.record).exists() and not (args.append or args.force):
            raise SpillHlsError(f"{args.record} exists; pass --append to add spills or --force to replace it")
        if not Path(args.record).absolute().parent.is_dir():
            raise SpillHlsError(f"--record: folder {Path(args.record).absolute().parent} does not exist")
    if args.plot:  # a link (dangling too), a folder, an existing file without --force: refused (M7)
        check_output_file(args.plot, args.force, (".png",), option="--plot")


def run(args: argparse.Namespace) -> int:
    _check(args)
    import torch

    from spill_hls.controllers import Controller
    from spill_hls.controllers.baselines import OpenLoop, Oracle
    from spill_hls.loop import run_loop
    from spill_hls.sim import SpillBatch, SpillModel, summarize

    dtype = getattr(torch, args.dtype)
    t0 = time.perf_counter()
    controller: Controller
    assumed = args.plant_config  # what the controller knows of the machine
    if args.controller in CONTROLLERS:
        controller = Oracle() if args.controller == "oracle" else OpenLoop()
    else:
        from spill_hls.artifact import load_model_with_payload
        from spill_hls.controllers.observer import assumed_machine, lift_strict

        # the plant stands in for the real machine: a model-based controller keeps assuming the
        # machine it was built for, whatever the spills are
        controller = lift_strict(load_model_with_payload(args.controller)[0])
        assumed = assumed_machine(controller)
    sdfs = []
    for start in range(0, args.spills, CHUNK):
        seeds = range(args.seed + start, args.seed + min(start + CHUNK, args.spills))
        spills = SpillBatch.draw(seeds, args.plant_config, device=args.device, dtype=dtype)
        model = SpillModel.for_spills(spills)
        with torch.no_grad():
            result = run_loop(controller, spills, model)
        sdfs.append(result.sdf)
        if start == 0:
            first, first_model = result, model
            if args.plot and args.controller != "none":
                with torch.no_grad():
                    first_raw = run_loop(OpenLoop(), spills, model)
            else:
                first_raw = result
        if args.record:
            from spill_hls.spill_log import spills_from_loop, write_spills

            logged = spills_from_loop(result, seeds, args.controller, assumed, args.controller == "none")
            write_spills(
                args.record, logged, append=args.append or start > 0, force=args.force and start == 0
            )
        del result, spills, model
    sdf = torch.cat(sdfs)
    mean, std = summarize(sdf)
    seconds = time.perf_counter() - t0
    if args.plot:
        from spill_hls.figure_spill import plot_spill

        plot_spill(
            first_raw,
            first,
            first_model,
            args.plot,
            title=f"spill seed {args.seed}, controller {args.controller}",
        )
    if args.json:
        print(
            json.dumps(
                {
                    "spills": args.spills,
                    "seed": args.seed,
                    "controller": args.controller,
                    "sdf_mean": round(mean, 6),
                    "sdf_std": round(std, 6),
                    "sdf_min": round(float(sdf.min()), 6),
                    "sdf_max": round(float(sdf.max()), 6),
                    "device": args.device,
                    "dtype": args.dtype,
                    "seconds": round(seconds, 3),
                    **({"plot": args.plot} if args.plot else {}),
                    **({"record": args.record} if args.record else {}),
                    **({"plant": args.plant} if args.plant else {}),
                }
            )
        )
    else:
        from spill_hls.untrusted import display

        label = "open loop" if args.controller == "none" else display(args.controller)
        print(
            f"{args.spills} spills (seeds {args.seed}..{args.seed + args.spills - 1}), "
            f"{label}: SDF {mean:.3f} +- {std:.3f} "
            f"(min {float(sdf.min()):.3f}, max {float(sdf.max()):.3f}; "
            f"{seconds:.2f} s on {args.device}, {args.dtype})"
        )
        if args.plot:
            print(f"wrote {display(args.plot)}")
        if args.record:
            print(f"{'appended to' if args.append else 'wrote'} {display(args.record)}")
    return 0
