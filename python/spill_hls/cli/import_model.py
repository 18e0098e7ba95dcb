"""`spill-hls import torch FILE` and `spill-hls import sb3 POLICY.zip`: your own network (a
torch.export program or TorchScript module, or a Stable-Baselines3 policy) as a model.pt that
evaluate, convert, verify and autotune take."""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "import", help="turn your own PyTorch network or SB3 policy into a model.pt", description=__doc__
    )
    kinds = p.add_subparsers(dest="source", metavar="SOURCE", parser_class=type(p))
    t = kinds.add_parser(
        "torch",
        help="a torch.export program (.pt2) or TorchScript file",
        description="Read the network's graph, map it onto the layers spill-hls converts, and check its "
        "float forward against the module's on random ticks.",
    )
    t.add_argument("file", metavar="FILE", help="torch.export.save output (.pt2) or torch.jit.save output")
    t.add_argument(
        "--inputs",
        required=True,
        metavar="LIST",
        help="what the network reads per tick, concatenated in this order: error[,prev_action][,history=N] "
        "(the error e = s - 1, or with history=N the newest N errors oldest first; the previous action, A)",
    )
    t.add_argument("--clip", type=float, metavar="A", help="action limit, A (default: the 80 A rail)")
    _common(t)
    t.set_defaults(run=run_torch)
    s = kinds.add_parser(
        "sb3",
        help="a Stable-Baselines3 PPO/A2C/SAC/TD3 MlpPolicy trained on Spill-v0",
        description="The policy's deterministic actor (with the env's observation window as a line "
        "buffer and the action scaling) as dense layers; needs stable-baselines3 (pip install "
        "'spill-hls[sb3]').",
    )
    s.add_argument("file", metavar="POLICY.zip", help="the file model.save() wrote")
    _common(s)
    s.set_defaults(run=run_sb3)
    p.set_defaults(run=lambda args: p.error("name what to import: torch or sb3"))


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", required=True, metavar="MODEL.pt", help="model file to write")
    p.add_argument("--force", action="store_true", help="overwrite an existing model file")


def _check_output(args: argparse.Namespace) -> None:
    from spill_hls.errors import SpillHlsError

    if Path(args.output).exists() and not args.force:
        raise SpillHlsError(f"{args.output} exists; pass --force to overwrite it")


def _finish(args: argparse.Namespace, controller: object, what: str, provenance: dict) -> int:
    from spill_hls.artifact import save_model

    data = Path(args.file).read_bytes()
    prov = {
        "method": f"import {args.source}",
        "imported_from": Path(args.file).name,
        "imported_sha256": hashlib.sha256(data).hexdigest(),
        **provenance,
    }
    save_model(args.output, controller, prov, force=args.force)  # type: ignore[arg-type]
    print(f"imported {args.file} ({what}): {controller.summary()}")  # type: ignore[attr-defined]
    print(
        f"wrote {args.output}; next: spill-hls evaluate {args.output}, spill-hls convert {args.output} -o DIR"
    )
    return 0


def run_torch(args: argparse.Namespace) -> int:
    from spill_hls.convert.torch_files import load_module
    from spill_hls.convert.torch_import import import_module, parse_inputs

    _check_output(args)
    inputs = parse_inputs(args.inputs)
    module, what = load_module(args.file, inputs)
    controller, diff = import_module(module, inputs, args.clip)
    print(f"  float forward = the module's within {diff:.2g} A on 24 random ticks")
    return _finish(args, controller, what, {"inputs": args.inputs, "import_check_max_diff": diff})


def run_sb3(args: argparse.Namespace) -> int:
    from spill_hls.convert.sb3_import import import_sb3

    _check_output(args)
    controller, what, info = import_sb3(args.file)
    print("  read from the zip's JSON and policy.pth (weights only: nothing in the file was unpickled)")
    return _finish(args, controller, what, info)
