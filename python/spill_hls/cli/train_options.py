"""Refuse a `spill-hls train` option the chosen method does not read (rather than ignore it).

Each method's reads are listed where its path in train.run is simple enough to state exactly (the
PID searches); `--val-spills` is read by the observer search only (the other methods validate on
their own fixed set). An option counts as given when its value differs from the parser's default.
"""

from __future__ import annotations

import argparse

from spill_hls.errors import SpillHlsError

#: Always taken, whatever the method.
COMMON = {"method", "output", "force", "quiet", "run", "device", "seed"}
#: The options each listed method reads (train.run).
READS = {
    "pid-grid": {"train_spills", "clip"},
    "pid-gd": {"train_spills", "clip", "batch", "steps", "lr"},
}
#: Options only the listed methods read.
ONLY = {"val_spills": {"observer"}}


def _defaults(method: str) -> argparse.Namespace:
    from spill_hls.cli.train import add_parser

    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers())
    return parser.parse_args(["train", method, "-o", "-"])


def refuse_unread(args: argparse.Namespace) -> None:
    """One line naming the first option given that `args.method` does not read."""
    defaults = vars(_defaults(args.method))
    given = [k for k, v in vars(args).items() if k in defaults and v != defaults[k] and k not in COMMON]
    reads = READS.get(args.method)
    for key in given:
        if (reads is not None and key not in reads) or (key in ONLY and args.method not in ONLY[key]):
            flag = "--" + key.replace("_", "-")
            takes = ", ".join("--" + k.replace("_", "-") for k in sorted(reads)) if reads is not None else ""
            raise SpillHlsError(
                f"train {args.method} does not read {flag}"
                + (f" (it takes {takes})" if takes else f" (only {', '.join(sorted(ONLY[key]))} does)")
            )
