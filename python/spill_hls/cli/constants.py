"""`spill-hls constants MODEL --project P -o machine.bin`: the run-time constants of an observer
design for a machine (the model's observer rebuilt for `--plant` with its tuned parameters), the
words the host writes into the converted project between spills: no resynthesis. `--check FILE`
reads a constants file against the project instead (its header: version, project, shape).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from spill_hls.ir import IR


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "constants",
        help="write an observer design's run-time constants for a machine (reload without resynthesis)",
        description=__doc__,
    )
    p.add_argument("model", nargs="?", help="the observer model (model.pt or builtin:NAME)")
    p.add_argument("--project", required=True, metavar="DIR", help="the converted project (convert's folder)")
    p.add_argument("-o", "--output", metavar="FILE", help="the constants file to write (machine.bin)")
    p.add_argument(
        "--plant",
        metavar="SPEC",
        help="the machine: FIELD=VALUE pairs on the model's SpillConfig or a machine.json "
        "(default: the model's own machine)",
    )
    p.add_argument("--check", metavar="FILE", help="read FILE against the project instead of writing one")
    p.add_argument("--force", action="store_true", help="replace an existing output file")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from spill_hls.errors import SpillHlsError
    from spill_hls.hls.constants import design_hash, observer_op, read_constants
    from spill_hls.ir import load_ir

    ir = load_ir(args.project)
    op = observer_op(ir, args.project)
    if args.check is not None:
        if args.model is not None or args.output is not None or args.plant is not None:
            raise SpillHlsError("--check reads a file: it takes no MODEL, -o or --plant")
        got = observer_op(read_constants(args.check, ir))
        print(
            f"{args.check}: constants for {args.project} (design {design_hash(ir)}), latency {got.latency} "
            f"of at most {op.latency_max}, {op.constants_words():,} words: OK"
        )
        return 0
    if args.model is None or args.output is None:
        raise SpillHlsError("constants needs a MODEL and -o FILE (or --check FILE)")
    return _write(args, ir)


def _write(args: argparse.Namespace, ir: IR) -> int:
    """The block of the model's observer rebuilt for --plant, written for the design `ir`."""
    from spill_hls.artifact import load_model
    from spill_hls.convert.reload import observer_of, reloaded_ir
    from spill_hls.hls.constants import constants_bytes, design_hash, observer_op, write_constants
    from spill_hls.outputs import check_output_file
    from spill_hls.sim.plant import parse_plant, plant_label

    check_output_file(args.output, args.force)
    model = load_model(args.model)
    base = observer_of(model).config
    cfg = parse_plant(args.plant, base)
    design = reloaded_ir(model, cfg, ir)
    op = observer_op(design)
    path = write_constants(args.output, constants_bytes(design, op))
    used = len(cfg.lines)
    print(
        f"constants for {args.project} (design {design_hash(ir)}) from {args.model} on the machine "
        f"{plant_label(cfg, base)}: latency {op.latency} (queue {op.latency_max}), {used} of {op.lines} "
        f"line slots, {op.constants_words():,} words -> {path}"
    )
    return 0
