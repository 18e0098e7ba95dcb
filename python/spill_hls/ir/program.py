"""The IR as the C++ emulator reads it (spill_hls._core.emulator): tensor and table references by
index, formats as (W, I, signed, q, o, N) tuples, constants as raw integers.

`emulator(program, batch)` builds the C++ interpreter, turning its own refusals (an intermediate
wider than its exact 126 bits, a shape it cannot run) into one `IR: ...` line; `validate` builds one
for every IR, so convert refuses what the emulator could not execute, with the emulator's own rule.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from spill_hls._core import emulator as _emu
from spill_hls.fixed import parse_format
from spill_hls.ir.core import Const, IRError
from spill_hls.ir.ops import GRU, PID, Conv1DStream, Dense

if TYPE_CHECKING:
    from spill_hls.ir.ir import IR


def _fmt(precision: str) -> tuple[int, int, bool, int, int, int]:
    return parse_format(precision).spec


def _const(c: Const | None) -> dict[str, Any] | None:
    return None if c is None else {"format": _fmt(c.precision), "raw": [int(r) for r in c.raw]}


def program(ir: IR) -> dict[str, Any]:
    """The IR as the C++ emulator reads it: tensor and table references by index, formats parsed."""
    tix = {t.name: i for i, t in enumerate(ir.tensors)}
    bix = {t.name: i for i, t in enumerate(ir.tables)}
    layers: list[dict[str, Any]] = []
    for ly in ir.layers:
        d: dict[str, Any] = {"op": ly.op, "name": ly.name, "inputs": [tix[i] for i in ly.inputs],
                             "output": tix[ly.output], "accum": _fmt(ly.accum)}
        if isinstance(ly, Dense):
            d.update(relu=ly.activation == "relu", weight=_const(ly.weight), bias=_const(ly.bias))
        elif isinstance(ly, Conv1DStream):
            d.update(relu=ly.activation == "relu", weight=_const(ly.weight), bias=_const(ly.bias),
                     buffer=tix[ly.buffer], c_in=ly.c_in, c_out=ly.c_out, kernel=ly.kernel_size,
                     dilation=ly.dilation)
        elif isinstance(ly, GRU):
            d.update(hidden=ly.hidden, act=_fmt(ly.activation), table=_fmt(ly.table), w_ih=_const(ly.w_ih),
                     w_hh=_const(ly.w_hh), b_ih=_const(ly.b_ih), b_hh=_const(ly.b_hh),
                     sigmoid=bix[ly.sigmoid], tanh=bix[ly.tanh])
        elif isinstance(ly, PID):
            d.update(integral=tix[ly.integral], prev_error=tix[ly.prev_error], gains=_const(ly.gains),
                     limit=_const(ly.integral_limit))
        else:  # pragma: no cover - validate() admits no other op
            raise TypeError(f"no emulation of layer op {ly.op!r}")
        layers.append(d)
    out = ir.output
    return {
        "input": _fmt(ir.input_precision),
        "tensors": [{"name": t.name, "size": t.size, "format": _fmt(t.precision), "state": t.role == "state"}
                    for t in ir.tensors],
        "tables": [{"name": t.name, "size": t.size, "range": int(t.range),
                    "index_format": _fmt(t.index_precision), "values": _const(t.values)} for t in ir.tables],
        "layers": layers,
        "output": {"source": tix[out.source], "format": _fmt(out.precision), "bound_raw": int(out.bound_raw),
                   "feedback": tix[out.feedback] if out.feedback else None},
    }


def emulator(prog: dict[str, Any], batch: int, threads: int = 1) -> Any:
    """The C++ emulator of a program; its refusal of the program is one IRError line."""
    try:
        return _emu.Emulator(prog, batch, threads)
    except ValueError as exc:
        raise IRError(f"IR: {exc}") from None
