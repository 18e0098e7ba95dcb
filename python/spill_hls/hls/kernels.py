"""The project's firmware/kernels.h, put together from hls_templates/firmware: kernels/begin.h (the
includes and the table lookup), each op's kernel (firmware/ops/<op>.h, named after the op), and
kernels/end.h (the output stage), one blank line between them.

A new op adds its ops/<op>.h and is placed after the listed ones, by name; the list keeps the
order the kernels had in one file, so a project's kernels.h reads as it always has.
"""

from __future__ import annotations

from pathlib import Path

from spill_hls.hls.paths import templates_dir

#: Where firmware/kernels.h is written in a project, and where its pieces are in hls_templates/.
KERNELS_FILE = "firmware/kernels.h"
#: The op kernels in kernels.h's order (the order in which the ops were added).
ORDER = ("dense", "gru", "conv1d_stream", "pid", "clip", "observer")


def op_kernels(root: Path | None = None) -> list[Path]:
    """Every op's kernel header, in kernels.h's order."""
    found = {p.stem: p for p in ((root or templates_dir()) / "firmware" / "ops").glob("*.h")}
    return [found[op] for op in ORDER if op in found] + [found[op] for op in sorted(set(found) - set(ORDER))]


def kernels_header(root: Path | None = None) -> str:
    """The text of a project's firmware/kernels.h."""
    firmware = (root or templates_dir()) / "firmware"
    pieces = [firmware / "kernels" / "begin.h", *op_kernels(root), firmware / "kernels" / "end.h"]
    return "\n".join(p.read_text(encoding="utf-8") for p in pieces)
