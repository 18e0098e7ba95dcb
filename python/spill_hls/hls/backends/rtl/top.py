"""The project's own Verilog top around da4ml's pipelined tick: the state registers (the recurrent
state, the line buffers, the integrator, the previous action), one tick taken on `start`, the state
read as zeros when `reset_state` comes with it, and `valid` raised with the action after the
pipeline's latency (LATENCY = stages + 1 cycles from the start edge)."""

from __future__ import annotations

from dataclasses import dataclass

from spill_hls.errors import SpillHlsError
from spill_hls.hls.backends.rtl.trace import Traced, kif
from spill_hls.ir.precision import Precision


@dataclass(frozen=True)
class Slot:
    """One element of da4ml's packed port: its bits and their fixed-point reading."""

    offset: int
    k: int
    i: int
    f: int

    @property
    def width(self) -> int:
        return self.k + self.i + self.f


def slots(qints: list) -> list[Slot]:  # noqa: ANN001 - da4ml QInterval
    """The packed layout of da4ml's ports: element 0 at the low bits, each of its minimal width."""
    from da4ml.types import minimal_kif

    out, at = [], 0
    for q in qints:
        k, i, f = (int(v) for v in minimal_kif(q))
        w = max(k + i + f, 0)
        out.append(Slot(at, k, i, f) if w else Slot(at, 0, 0, 0))
        at += w
    return out


def _name(tensor: str, entry: int) -> str:
    return "st_" + "".join(ch if ch.isalnum() else "_" for ch in tensor) + f"_{entry}"


def _extract(bus: str, s: Slot, p: Precision, where: str) -> str:
    """The raw word of precision p held in slot s of `bus` (sign- or zero-extended, shifted up to p's
    LSB; the value is p's, so no bit it keeps is lost)."""
    w, frac = p.width, p.frac
    if s.width == 0:
        return f"{w}'d0"
    shift = frac - s.f
    if shift < 0:
        raise SpillHlsError(
            f"backend rtl: {where} has {s.f} fraction bits in the traced tick, {p} has {frac}"
        )
    hi = s.offset + s.width - 1
    bits = f"{bus}[{hi}:{s.offset}]"
    body = s.width + shift
    if body >= w:  # keep the low w bits (the rest repeat the sign)
        keep = w - shift
        return (
            f"{{{bus}[{s.offset + keep - 1}:{s.offset}], {shift}'d0}}"
            if shift
            else f"{bus}[{s.offset + w - 1}:{s.offset}]"
        )
    ext = f"{{{w - body}{{{bus}[{hi}]}}}}" if s.k else f"{w - body}'d0"
    return "{" + ext + ", " + bits + (f", {shift}'d0" if shift else "") + "}"


def top_verilog(t: Traced, core: str, stages: int, top: str) -> str:
    """The top module `top` around the pipelined core module `core` of `stages` stages."""
    ins, outs = slots(list(t.comb.inp_qint)), slots(list(t.comb.out_qint))
    for (name, j, p), s in zip(t.inputs, ins, strict=True):
        if (s.k, s.i, s.f) != kif(p):
            raise SpillHlsError(f"backend rtl: da4ml packs {name}[{j}] as {s}, not as {p}")
    n_in, n_out = sum(s.width for s in ins), sum(s.width for s in outs)
    sample = t.inputs[0][2]
    action = t.outputs[0][2]
    regs, feed, caps = [], [], []
    for name, j, p in t.inputs[1:]:
        regs.append(f"    reg [{p.width - 1}:0] {_name(name, j)} = {p.width}'d0;")
        feed.append(f"reset_state ? {p.width}'d0 : {_name(name, j)}")
    feed = [*reversed(feed), "s_raw"]
    for (name, j, p), s in zip(t.outputs, outs, strict=True):
        dst = "action" if name == "action" else _name(name, j)
        caps.append(f"            {dst} <= {_extract('core_out', s, p, f'{name}[{j}]')};")
    lat = stages + 1
    return "\n".join(
        [
            "`timescale 1 ns / 1 ps",
            "// spill-hls: one tick of the controller per `start`; the state lives here, the",
            f"// arithmetic in da4ml's {core} ({stages} pipeline stages). valid rises {lat} cycles",
            "// after the start edge, with the action's raw word; reset_state (with start) reads the",
            "// state as zeros: the first sample of a spill.",
            f"module {top} (",
            "    input clk,",
            "    input start,",
            "    input reset_state,",
            f"    input [{sample.width - 1}:0] s_raw,",
            "    output reg valid = 1'b0,",
            f"    output reg [{action.width - 1}:0] action = {action.width}'d0",
            ");",
            f"    localparam LATENCY = {lat};",
            *regs,
            f"    reg [{stages}:0] busy = {stages + 1}'d0;",
            f"    wire [{n_in - 1}:0] core_inp = {{{', '.join(feed)}}};",
            f"    wire [{max(n_out, 1) - 1}:0] core_out;",
            f"    {core} core (.clk(clk), .model_inp(core_inp), .model_out(core_out));",
            "    always @(posedge clk) begin",
            f"        busy <= {{busy[{stages - 1}:0], start}};" if stages else "        busy <= start;",
            f"        valid <= busy[{stages}];",
            f"        if (busy[{stages}]) begin",
            *caps,
            "        end",
            "    end",
            "endmodule",
            "",
        ]
    )
