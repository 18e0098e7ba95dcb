"""Run the `spill-hls` CLI in-process and check the project's contract for bad input."""

from __future__ import annotations

from spill_hls.cli import main


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of `spill-hls ARGV`."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def one_error_line(capsys, *argv: str) -> str:
    """The single `error: ...` line of a command that must exit 2; fails the test otherwise."""
    code, _, err = run_cli(capsys, *argv)
    lines = [ln for ln in without_progress(err).strip().splitlines() if not ln.startswith("warning: ")]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (code, err[-2000:])
    return lines[0]


def without_progress(err: str) -> str:
    """stderr less a long command's progress lines (its header and the indented stage lines that
    precede any error)."""
    lines = err.splitlines(keepends=True)
    while lines and (lines[0].startswith("spill-hls verify ") or lines[0].startswith("  ")):
        lines.pop(0)
    return "".join(lines)
