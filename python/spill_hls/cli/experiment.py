"""`spill-hls experiment {table1,table2,table3,figure1,figure2,robustness,adaptation}`: the paper's
experiments, the shipped controllers under model mismatch, and the observer adapted between
spills.

Each table cell is trained and evaluated once and cached in DIR/cells/ under a hash of its
configuration, so an interrupted run resumes where it stopped; --quick is a small version.
"""

from __future__ import annotations

import argparse

EXPERIMENTS = ("table1", "table2", "table3", "figure1", "figure2", "robustness", "adaptation")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("experiment", help="regenerate a table or figure of the paper", description=__doc__)
    p.add_argument("name", choices=EXPERIMENTS)
    p.add_argument("--quick", action="store_true", help="tiny version (seconds), for tests")
    p.add_argument(
        "-o",
        "--output",
        default="experiments",
        metavar="DIR",
        help="output folder (default ./experiments); cells are cached in DIR/cells",
    )
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    p.add_argument(
        "--eval-spills", type=int, default=None, help="evaluation spills (default 1000; --quick 16)"
    )
    p.add_argument(
        "--max-cells",
        type=int,
        default=None,
        help="train at most N new cells this run, then write what is done",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="train the missing cells as Ray tasks: on a local Ray, or on the cluster "
        'at ADDRESS (needs the extra: pip install "spill-hls[ray]")',
    )
    p.add_argument(
        "--seeds",
        type=int,
        default=1,
        metavar="N",
        help="training seeds per GRU/TCN/PID+GD cell (1); the table gives their mean "
        "and the range of the seeds' means",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite DIR/NAME.md/.json/.png even if an earlier run did not write them",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from spill_hls.training.common import resolve_device
    from spill_hls.training.experiments import run_experiment

    written = run_experiment(
        args.name,
        args.output,
        quick=args.quick,
        device=resolve_device(args.device),
        eval_spills=args.eval_spills,
        max_cells=args.max_cells,
        progress=not args.quiet,
        force=args.force,
        seeds=args.seeds,
        ray=args.ray,
    )
    for path in written:
        print(f"wrote {path}")
    return 0
