"""The C++ emulator of an IR (spill_hls._core.emulator), which reads ir.json's own mapping. It is a
consumer of the IR, beside the backends and the estimator, so the IR does not import it.

There is one schema from Python to C++: `IR.to_dict()` (what ir.json holds) is what the emulator
reads, field by field and by the same names (cpp/bindings/emulator.cpp; each op's fields in
cpp/emulator/ops/<op>.hpp). `emulator(ir_dict, batch)` builds the interpreter, turning its own
refusals (a missing or mistyped field, an intermediate wider than its exact 126 bits, a shape it
cannot run) into one `IR: ...` line; convert asks `check_runs` of every IR it builds, so it
refuses what the emulator could not execute, with the emulator's own rule.
"""

from __future__ import annotations

from typing import Any

from spill_hls._core import emulator as _emu
from spill_hls.ir import IR
from spill_hls.ir.core import IRError


def emulator(ir: dict[str, Any], batch: int, threads: int = 1) -> Any:
    """The C++ emulator of an IR's mapping (`IR.to_dict()`); its refusal is one IRError line."""
    try:
        return _emu.Emulator(ir, batch, threads)
    except ValueError as exc:
        raise IRError(f"IR: {exc}") from None


def check_runs(ir: IR) -> None:
    """Refuse, in one `IR: ...` line, an IR the emulator could not execute (its 126-bit
    intermediates, its shapes): what only the C++ side knows, by its own rule."""
    emulator(ir.to_dict(), 1)
