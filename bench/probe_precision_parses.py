"""Count Precision.parse calls on values that are already a Precision (and on text), over
`spill-hls convert` of every shipped model on both backends at its default reuse, by call site.

    python bench/probe_precision_parses.py

A typed value parsed again is a leftover of the string-typed IR: the count should be 0.
"""

from __future__ import annotations

import collections
import contextlib
import io
import sys
import tempfile

from spill_hls.artifact import builtin_models
from spill_hls.cli import main as cli_main
from spill_hls.ir import precision as P
from spill_hls.ir.core import BACKENDS


def main() -> int:
    orig = P.Precision.parse
    calls: collections.Counter[str] = collections.Counter()
    sites: collections.Counter[str] = collections.Counter()

    def counting(text: str | P.Precision) -> P.Precision:
        kind = "typed" if isinstance(text, P.Precision) else "text"
        calls[kind] += 1
        if kind == "typed":
            f = sys._getframe(1)
            sites[f"{f.f_code.co_filename.split('spill_hls/')[-1]}:{f.f_code.co_name}"] += 1
        return orig(text)

    P.Precision.parse = staticmethod(counting)  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for name in sorted(builtin_models()):
                for backend in BACKENDS:
                    out, err = io.StringIO(), io.StringIO()
                    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                        cli_main(
                            [
                                "convert",
                                f"builtin:{name}",
                                "-o",
                                f"{tmp}/{name}-{backend}",
                                "--backend",
                                backend,
                            ]
                        )
    finally:
        P.Precision.parse = orig  # type: ignore[method-assign]
    print(f"Precision.parse on a Precision: {calls['typed']}, on text: {calls['text']}")
    for site, n in sites.most_common():
        print(f"{n:7d} {site}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
