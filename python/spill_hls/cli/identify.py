"""`spill-hls identify LOG.h5 -o machine.json`: the machine behind logged spills (latency,
screening, slow transit, ripple scale, mains offset, extra lines), as a SpillConfig that
`train observer --machine`, `evaluate --plant` and `constants --plant` read."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from spill_hls.errors import SpillHlsError
from spill_hls.outputs import check_output_file, write_text_atomic


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("identify", help="identify the machine from logged spills", description=__doc__)
    p.add_argument(
        "logs",
        nargs="+",
        metavar="LOG",
        help="HDF5 spill logs (simulate --record), or two-column text spills (time in ms, protons)",
    )
    p.add_argument("-o", "--output", metavar="machine.json", help="write the identified machine here")
    p.add_argument("--last", type=int, default=None, metavar="N", help="use only the last N logged spills")
    p.add_argument("--max-lines", type=int, default=2, help="extra ripple lines searched (0-2, default 2)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--force", action="store_true", help="overwrite the -o file")
    p.set_defaults(run=run)


def _load(paths: list[str]) -> tuple[list, list[int]]:
    from spill_hls.spill_log import read_log, spill_from_text

    spills = []
    for name in paths:
        if Path(name).suffix.lower() in (".h5", ".hdf5"):
            spills.extend(read_log(name).spills)
        else:
            spills.append(spill_from_text(name))
    return spills, [s.spill_id for s in spills]


def run(args: argparse.Namespace) -> int:
    if args.output:
        check_output_file(args.output, args.force, (".json",))
    if not 0 <= args.max_lines <= 2:
        raise SpillHlsError(f"--max-lines must be 0, 1 or 2, got {args.max_lines}")
    if args.last is not None and args.last < 1:
        raise SpillHlsError(f"--last must be at least 1, got {args.last}")
    import numpy as np

    from spill_hls.artifact import load_model_with_payload
    from spill_hls.identify.machine import identify_machine
    from spill_hls.sim.plant import machine_document
    from spill_hls.training.common import tune_threads

    spills, ids = _load(args.logs)
    if args.last is not None:
        spills, ids = spills[-args.last :], ids[-args.last :]
    base = spills[0].assumed
    if any(s.assumed.cycles != base.cycles or s.assumed.dt != base.dt for s in spills):
        raise SpillHlsError("the logged spills differ in their length or sample period")
    tune_threads()
    from spill_hls.controllers.observer import HarmonicObserver

    observer = load_model_with_payload("builtin:observer")[0]
    assert isinstance(observer, HarmonicObserver)
    params = observer.params  # the tuned constants the machine's observer is rebuilt with
    result = identify_machine(
        np.stack([s.intensity for s in spills]),
        np.stack([s.action for s in spills]),
        base,
        params,
        open_loop=all(s.open_loop for s in spills),
        spill_ids=ids,
        max_lines=args.max_lines,
    )
    ident = {"logs": [str(p) for p in args.logs], **result.to_dict()}
    if args.output:
        write_text_atomic(args.output, json.dumps(machine_document(result.machine, ident), indent=1) + "\n")
    if args.json:
        print(json.dumps({"schema": 1, "machine": machine_document(result.machine)["config"], **ident}))
        return 0
    print(f"identified from {len(spills)} spill(s) ({result.seconds:.1f} s), {100 * 0.9:g} % intervals:")
    for name, e in result.estimates.items():
        interval = f"  [{e.lo:.4g}, {e.hi:.4g}]" if e.lo is not None and e.hi is not None else ""
        flag = "" if e.identified else "  (not identified)"
        note = f"  {e.note}" if e.note and e.identified else ""
        print(f"  {name:<14}{e.value:>10.4g}{interval}{flag}{note}")
    for f, a in result.lines:
        print(f"  extra line    {f:>10.4g} Hz, {a:.3g} A")
    if not result.lines:
        print("  extra lines   none found")
    for w in result.warnings:
        print(f"warning: {w}")
    if args.output:
        print(f"wrote {args.output}")
    return 0
