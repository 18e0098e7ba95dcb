"""`spill-hls autotune MODEL --tolerance 0.002 [-o hls.yaml]`: the cheapest precision (by the
resource estimate) whose emulated closed-loop SDF loss stays within the tolerance."""

from __future__ import annotations

import argparse
import math
import sys

from spill_hls.errors import SpillHlsError
from spill_hls.outputs import check_output_file, write_text_atomic


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "autotune",
        help="search per-tensor widths and table sizes for the cheapest design",
        description=__doc__,
    )
    p.add_argument("model", help="model file or builtin:NAME")
    p.add_argument("--tolerance", type=float, default=0.002, help="largest mean SDF loss (default 0.002)")
    p.add_argument("--spills", type=int, default=200, help="validation spills per trial (default 200)")
    p.add_argument("--step", type=int, default=2, help="fraction bits dropped per trial (default 2)")
    p.add_argument("--threads", type=int, default=1, help="emulator threads (default 1)")
    p.add_argument(
        "--config",
        metavar="YAML",
        default=None,
        help="the HLS config to start from (default: the model's own NAME.hls.yaml if it ships "
        "one, else the converter's defaults)",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="YAML",
        help="write the config here, a .yaml file (and a table "
        "of the trials next to it, .md); default: print it",
    )
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from spill_hls.verify.autotune import autotune

    if not 0 <= args.tolerance < math.inf:
        raise SpillHlsError(f"--tolerance must be finite and >= 0, got {args.tolerance}")
    if not 1 <= args.spills <= 100_000:
        raise SpillHlsError(f"--spills must be in [1, 100000], got {args.spills}")
    if args.step < 1:
        raise SpillHlsError(f"--step must be >= 1, got {args.step}")
    out = table_path = None
    if args.output:
        # The config must be YAML, so its trials table (the same name, .md) is never the same file.
        out = check_output_file(args.output, args.force, (".yaml", ".yml"), parents=True)
        table_path = check_output_file(out.with_suffix(".md"), args.force, parents=True)
    result = autotune(
        args.model,
        args.tolerance,
        args.spills,
        args.step,
        threads=max(1, args.threads),
        progress=True,
        config=args.config,
    )
    table = result.table()
    if out:
        assert table_path is not None
        write_text_atomic(out, result.yaml())
        write_text_atomic(
            table_path, f"# spill-hls autotune {args.model}, tolerance {args.tolerance:g}\n\n{table}\n"
        )
        sys.stdout.write(f"{table}\n\nconfig: {out}\ntrials: {table_path}\n")
    else:
        sys.stdout.write(f"{table}\n\n{result.yaml()}")
    return 0
