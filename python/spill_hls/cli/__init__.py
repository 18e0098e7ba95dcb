"""The `spill-hls` command line: parses arguments and hands them to the library; holds no logic."""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn

from spill_hls import __version__
from spill_hls.errors import SpillHlsError
from spill_hls.untrusted import display

# Each command is a module of this package with `add_parser(subparsers)` and `run(args) -> int`,
# listed here explicitly (no folder scanning), in pipeline order. The modules import their heavy
# dependencies (torch, the C++ core) inside `run`, so `spill-hls --help` stays fast.
COMMANDS: tuple[str, ...] = (
    "simulate",
    "identify",
    "compare_reference",
    "train",
    "import_model",
    "evaluate",
    "experiment",
    "models",
    "convert",
    "constants",
    "verify",
    "autotune",
)


class _Parser(argparse.ArgumentParser):
    """argparse with the project's convention: one `error: ...` line and exit status 2."""

    def error(self, message: str) -> NoReturn:  # noqa: D102
        sys.stderr.write(f"error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="spill-hls",
        description="Train Mu2e spill-regulation controllers on the spill model, convert them to "
        "HLS C++ (ap_fixed for Vitis HLS, ac_fixed for Intel oneAPI), and verify the fixed-point design "
        "in the 10 kHz loop.",
    )
    parser.add_argument("--version", action="version", version=f"spill-hls {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in COMMANDS:
        importlib.import_module(f"spill_hls.cli.{module}").add_parser(sub)
    return parser


def _is_allocation_failure(exc: BaseException) -> bool:
    """A MemoryError, or torch's RuntimeError for a failed allocation (CPU or CUDA)."""
    if isinstance(exc, MemoryError):
        return True
    text = str(exc)
    return isinstance(exc, RuntimeError) and (
        "can't allocate memory" in text or "out of memory" in text or "DefaultCPUAllocator" in text
    )


def _tolerant_streams() -> None:
    """Names the user gave (a file name with a non-UTF-8 byte) must not make printing fail."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            reconfigure(errors="backslashreplace")


def main(argv: list[str] | None = None) -> int:
    _tolerant_streams()
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_help()
        return 2
    try:
        return int(args.run(args) or 0)
    except SpillHlsError as exc:  # its names are the user's or a project's: shown, not obeyed (M16)
        first, *rest = str(exc).split("\n")  # a tool's output below (a failed build), indented
        sys.stderr.write("".join([f"error: {display(first)}\n", *(f"  {display(ln)}\n" for ln in rest)]))
        return 2
    except (MemoryError, RuntimeError) as exc:
        if not _is_allocation_failure(exc):
            raise
        sys.stderr.write(
            f"error: out of memory ({type(exc).__name__}); try fewer spills or a smaller batch\n"
        )
        return 2
    except BrokenPipeError:  # the reader went away (`spill-hls ... | head`): not an error of ours
        sys.stderr.close()
        return 0
    except OSError as exc:  # a path the user gave cannot be read or written
        where = f": {exc.filename}" if exc.filename else ""
        sys.stderr.write(f"error: {exc.strerror or exc}{where}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
