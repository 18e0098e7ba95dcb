"""`spill-hls verify PROJECT_DIR`: the fixed-point emulator against the float model in the closed
loop, bit accuracy against the csim, latency and resources; a report in the project folder."""

from __future__ import annotations

import argparse
import json
import math
import sys
from contextlib import nullcontext
from pathlib import Path

from spill_hls.errors import SpillHlsError
from spill_hls.outputs import probe_writable

#: More emulator threads than this buys nothing (they split the spills of one batch); a C int.
MAX_THREADS = 1024


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "verify",
        help="verify a converted project (SDF fixed vs float, bit accuracy, budget)",
        description=__doc__,
    )
    p.add_argument("project", metavar="PROJECT_DIR", help="a folder written by spill-hls convert")
    p.add_argument(
        "--spills", type=int, default=1000, help="evaluation spills in the closed loop (default 1000)"
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=0.005,
        help="largest acceptable mean SDF loss, float minus fixed, either way (default 0.005)",
    )
    p.add_argument(
        "--csim-spills",
        type=int,
        default=20,
        help="spills whose raw action words are compared with the csim (default 20; 0 skips)",
    )
    p.add_argument("--threads", type=int, default=1, help="emulator threads (default 1)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    p.add_argument(
        "--constants",
        metavar="FILE",
        help="an observer design reloaded with these run-time constants (spill-hls constants)",
    )
    p.add_argument(
        "--plant",
        metavar="SPEC",
        help="with --constants: the machine of the loop (FIELD=VALUE pairs or a machine.json; "
        "default the model's)",
    )
    p.add_argument(
        "--machine",
        metavar="SPEC",
        help="with --constants: the machine they were written for, whose rebuilt observer is the "
        "float reference (default the --plant): identified constants run on the true plant",
    )
    p.add_argument(
        "--stress",
        type=int,
        nargs="?",
        const=200,
        default=0,
        metavar="N",
        help="also the stress sequences (gaps, lost beam, no beam, floor, zero and ceiling samples) "
        "against the csim, and N evaluation spills with a random 1-10 ms gap (default 200)",
    )
    p.add_argument(
        "--place",
        choices=["ecp5"],
        help="an RTL project: place and route with nextpnr on a Lattice ECP5 (LFE5U-85F) for its Fmax",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from spill_hls.hls.destination import project_lock
    from spill_hls.progress import Reporter

    reporter = Reporter()
    reporter.hold()  # printed once the project passes its checks (a refusal stays one line)
    reporter.line(
        f"spill-hls verify {args.project}: {args.spills} evaluation spills in the closed loop, float "
        f"model then fixed point; {args.csim_spills} through the csim"
    )
    from spill_hls.verify.check import verify_project
    from spill_hls.verify.report import json_safe, summary_lines, write_report

    if not 1 <= args.spills <= 1000:
        raise SpillHlsError(f"--spills must be in [1, 1000] (the evaluation set), got {args.spills}")
    if not 0 <= args.stress <= 1000:
        raise SpillHlsError(f"--stress takes 0-1000 gap spills, got {args.stress}")
    if args.csim_spills < 0:
        raise SpillHlsError(f"--csim-spills must be >= 0, got {args.csim_spills}")
    if not 0 <= args.tolerance < math.inf:
        raise SpillHlsError(f"--tolerance must be finite and >= 0, got {args.tolerance}")
    project = Path(args.project)
    if project.exists() and not project.is_dir():
        raise SpillHlsError(f"{project} is not a folder; verify takes a project folder written by convert")
    if project.is_dir():  # the report goes into the project: refuse a read-only one before the run
        probe_writable(project)
    if args.plant is not None and args.constants is None:
        raise SpillHlsError("--plant needs --constants: the design's constants for that machine")
    if args.machine is not None and args.constants is None:
        raise SpillHlsError("--machine needs --constants: the machine those constants were written for")
    threads = max(1, min(args.threads, MAX_THREADS))  # the emulator uses at most one per spill anyway
    # a convert --force cannot swap the project out between the reading and the report (L17)
    with project_lock(project, exclusive=False) if project.is_dir() else nullcontext():
        result = verify_project(
            project,
            args.spills,
            args.tolerance,
            args.csim_spills,
            threads,
            constants=args.constants,
            plant=args.plant,
            machine=args.machine,
            stress=args.stress,
            reporter=reporter,
            place=args.place,
        )
        files = write_report(result)
    if args.json:
        sys.stdout.write(json.dumps(json_safe(result.summary()), indent=1, allow_nan=False) + "\n")
    else:
        sys.stdout.write("\n".join(summary_lines(result)) + "\n")
        sys.stdout.write(f"  report: {files[0]}\n")
    return 0 if not result.failures else 1
