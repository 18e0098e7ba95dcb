"""Every op of the IR is one unit: what names it (its class, its kernel, its template) is found only
in the files named after it, the IR's specification and the frontend that emits it."""

from __future__ import annotations

import fnmatch
import shutil
import subprocess
from pathlib import Path

import pytest

from spill_hls.ir.ops import OPS

ROOT = Path(__file__).resolve().parents[1]
#: Where any op may be named: the IR's specification and the frontends that emit the ops (the
#: shipped controllers' and a user's network's: its torch graph reader and the IR it builds).
SHARED = {
    "python/spill_hls/convert/IR.md",
    "python/spill_hls/convert/frontend.py",
    "python/spill_hls/convert/graph_build.py",
    "python/spill_hls/convert/torch_import.py",
}
#: Files named after the op (OP: the op's name): the IR module, the emulator kernel, the
#: templates, the firmware kernel, the estimator's rules, each backend's schedule; and any file whose
#: name holds the op's (firmware/spill_observer.h, convert/observer_values.py).
OWN = (
    "python/spill_hls/ir/ops/OP.py",
    "cpp/emulator/ops/OP.hpp",
    "hls_templates/ops/OP.j2",
    "hls_templates/firmware/ops/OP.h",
    "python/spill_hls/estimate/ops/OP.py",
    "python/spill_hls/hls/backends/*/ops/OP.py",
    "*/*OP*",
)
#: Files that name one op for a feature of that op alone, not named after it (yet): the observer's
#: run-time constants (the host's block and its reload into a converted design).
EXCEPTIONS = {
    "observer": {"python/spill_hls/hls/constants.py", "python/spill_hls/convert/reload.py"},
    # the RTL backend's tracer names each fixed-point op it traces into da4ml (its per-op parts
    # belong in hls/backends/rtl/ops/OP.py, as the HLS backends' schedules are; not moved yet)
    **{
        op: {"python/spill_hls/hls/backends/rtl/trace.py"}
        for op in ("dense", "gru", "conv1d_stream", "pid", "clip")
    },
}


def op_pattern(op: str) -> str:
    """What names `op` in code: its class imported, built, annotated, tested for, or called on, and
    its kernel, template and module paths."""
    c = OPS[op].__name__
    names = [
        rf"import .*\b{c}\b",
        rf"^\s+{c},$",
        rf"(^|[^.[:alnum:]_]){c}\(",
        rf"(^|[^.[:alnum:]_]){c}\.[a-z_]",
        rf"struct {c}\b",
        rf"-> {c}\b",
        rf"[[:alnum:]_]: {c}( \||[],)=]|$)",
        rf"[[:alnum:]_] \| {c}\b",
        rf"isinstance\([^)]*\b{c}\b",
        rf"\[{c}\]",
    ]
    return "|".join([*names, rf"ops/{op}\b", rf"ops\.{op}\b", rf"spill::{op}\b", rf"void {op}\("])


def hits(pattern: str) -> set[str]:
    """The tracked source files where git grep -E finds `pattern`."""
    if not (ROOT / ".git").exists() or shutil.which("git") is None:
        pytest.skip("needs the git checkout")
    out = subprocess.run(
        ["git", "grep", "-l", "-E", pattern, "--", "python", "cpp", "hls_templates", "CMakeLists.txt"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert out.returncode in (0, 1), out.stderr
    return {p for p in out.stdout.split() if not p.endswith(".md") or p in SHARED}  # code, not prose


def allowed(op: str, path: str) -> bool:
    own = [g.replace("OP", op) for g in OWN]
    return path in SHARED | EXCEPTIONS.get(op, set()) or any(fnmatch.fnmatch(path, g) for g in own)


@pytest.mark.parametrize("op", sorted(OPS))
def test_the_op_lives_in_its_own_files(op: str) -> None:
    found = hits(op_pattern(op))
    assert f"python/spill_hls/ir/ops/{op}.py" in found  # the pattern finds the op where it is defined
    assert sorted(p for p in found if not allowed(op, p)) == []


def test_the_pattern_finds_an_op_named_elsewhere(tmp_path: Path) -> None:
    """The check is not vacuous: an op's class imported, annotated or tested for is found, a
    sentence or another class that ends in its name is not."""
    if shutil.which("git") is None:
        pytest.skip("needs git")
    c = OPS["gru"].__name__
    named = [
        f"from spill_hls.ir import IR, {c}, Precision",
        f"def f(ly: {c}) -> int:",
        f"isinstance(x, (Dense, {c}))",
    ]
    prose = [f"#: {c} hidden size", f"torch.nn.{c}(4, 8)", f"Harmonic{c}(x)", f"the Tiny {c}."]
    for i, line in enumerate(named + prose):
        (tmp_path / f"{i}.py").write_text(line + "\n")
    found = subprocess.run(
        ["git", "grep", "--no-index", "-l", "-E", op_pattern("gru"), "--", "."],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    ).stdout.split()
    assert sorted(found) == [f"{i}.py" for i in range(len(named))]
    assert not allowed("gru", "python/spill_hls/estimate/estimate.py")
