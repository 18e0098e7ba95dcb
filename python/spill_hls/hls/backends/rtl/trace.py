"""One tick of a fixed-point controller traced into a da4ml program (convert/IR.md, sections 3-6).

The program is a pure function: its inputs are the quantised sample s (the input precision) and
every entry of every state tensor, its outputs the action word and every state entry after the
tick. The Verilog top (top.py) holds the state in registers and feeds it back; a reset feeds zeros.
Each cast of the IR becomes a da4ml `quantize` with the same rounding and overflow, the sigmoid and
tanh tables unary lookups over the same index; the float observer is refused in one line.
"""

from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal
from typing import Any

import numpy as np

from spill_hls.errors import SpillHlsError
from spill_hls.ir import IR, Const
from spill_hls.ir.core import Table
from spill_hls.ir.ops import Op
from spill_hls.ir.ops.clip import Clip
from spill_hls.ir.ops.conv1d_stream import Conv1DStream
from spill_hls.ir.ops.dense import Dense
from spill_hls.ir.ops.gru import GRU
from spill_hls.ir.ops.pid import PID
from spill_hls.ir.precision import Precision

#: IR rounding and overflow modes da4ml's quantize implements exactly (its TRN is floor, its RND
#: adds half an LSB then floors: AP_RND's ties toward +inf).
ROUND = {"TRN": "TRN", "RND": "RND"}
OVERFLOW = {"WRAP": "WRAP", "SAT": "SAT", "SAT_SYM": "SAT_SYM"}
#: Constants above this many bits leave da4ml's adder-graph solver (it reads them as float32).
CMVM_MAX_BITS = 24
#: The sample's port name (no tensor name has brackets).
SAMPLE = "(s)"


def _da():  # noqa: ANN202 - da4ml is an optional dependency (the rtl extra)
    from spill_hls.hls.backends.rtl.tools import require

    require("da4ml")
    import da4ml.trace as t

    return t


def kif(p: Precision) -> tuple[int, int, int]:
    """da4ml's (sign bit, integer bits without it, fraction bits) of an IR precision."""
    k = int(p.signed)
    return k, p.integer - k, p.width - p.integer


def modes(p: Precision, where: str) -> tuple[str, str]:
    """(overflow, round) in da4ml's words; one line for a mode it has no exact form of."""
    q, o = p.quant[3:], p.overflow[3:]
    if q not in ROUND or o not in OVERFLOW or p.format.n:
        raise SpillHlsError(
            f"backend rtl: {where}'s precision {p} uses a mode da4ml cannot express "
            "(it has TRN and RND rounding, WRAP, SAT and SAT_SYM overflow, no saturation bits)"
        )
    return OVERFLOW[o], ROUND[q]


def cast(x: Any, p: Precision, where: str) -> Any:
    """cast(P, x) of IR.md section 1 on a FixedVariable."""
    k, i, f = kif(p)
    o, q = modes(p, where)
    return x.quantize(k, i, f, overflow_mode=o, round_mode=q)


def values(c: Const) -> np.ndarray:
    """A constant's exact values (raw * 2^-F; exact in float64, constants are at most 53 bits)."""
    p = Precision.parse(c.precision)
    return (np.asarray(c.raw, dtype=np.float64) * 2.0**-p.frac).reshape(c.shape)


def _bound(v: Any) -> float:
    return float(max(abs(v.low), abs(v.high)))


def _select_negative(c: Any, a: Any, b: Any) -> Any:
    """a where c < 0, else b (c's interval decides it when it can)."""
    if c.low >= 0:
        return b
    if c.high < 0:
        return a
    return c.msb_mux(a, b)


@dataclass
class Traced:
    """The traced tick: da4ml's combinational program and what its ports hold, in order."""

    comb: Any  #: da4ml CombLogic
    inputs: list[tuple[str, int, Precision]]  #: (tensor, entry, precision); "s" first
    outputs: list[tuple[str, int, Precision]]  #: ("action", 0, output) first, then the state


class Tick:
    """The environment of one tick: tensor name -> list of FixedVariable."""

    def __init__(self, ir: IR) -> None:
        self.ir = ir
        self.env: dict[str, list[Any]] = {}

    def precision(self, name: str) -> Precision:
        return Precision.parse(self.ir.tensor(name).precision)

    def read(self, names: list[str]) -> list[Any]:
        return [v for n in names for v in self.env[n]]

    # ----- dot products: an exact accumulator takes da4ml's adder graph, else the IR's order
    def dot(
        self,
        w: np.ndarray,
        b: np.ndarray | None,
        x: list[Any],
        acc: Precision,
        where: str,
        consts: list[Const],
    ) -> list[Any]:
        """acc_o = A(b_o); acc_o = A(acc_o + w[o, j] x_j) for j ascending (IR.md `dense`)."""
        bias = np.zeros(w.shape[0]) if b is None else b
        if not self._exact(w, bias, x, acc):
            out = []
            for o in range(w.shape[0]):
                a = cast(self._const(float(bias[o]), x), acc, where)
                for j, xj in enumerate(x):
                    a = cast(a + xj * float(w[o, j]), acc, where)
                out.append(a)
            return out
        if any(Precision.parse(c.precision).width > CMVM_MAX_BITS for c in consts):
            sums = [
                self._sum([xj * float(wj) for xj, wj in zip(x, row, strict=True) if wj != 0], x) for row in w
            ]
        else:
            arr = _da().FixedVariableArray(np.array(x, dtype=object), hwconf=x[0].hwconf)
            sums = list((arr @ np.ascontiguousarray(w.T))._vars.ravel())
        return [
            cast(s + float(bo), acc, where) if bo else cast(s, acc, where)
            for s, bo in zip(sums, bias, strict=True)
        ]

    def _sum(self, terms: list[Any], like: list[Any]) -> Any:
        if not terms:
            return self._const(0.0, like)
        out = terms[0]
        for t in terms[1:]:
            out = out + t
        return out

    @staticmethod
    def _const(v: float, like: list[Any]) -> Any:
        from da4ml.trace import FixedVariable

        return FixedVariable.from_const(Decimal(v), like[0].hwconf, 1)

    @staticmethod
    def _exact(w: np.ndarray, b: np.ndarray, x: list[Any], acc: Precision) -> bool:
        """Whether every partial sum of every row is a value of `acc` (then no cast changes one)."""
        xs = np.array([_bound(v) for v in x])
        steps = [float(v.step) for v in x]
        lsb = 2.0**-acc.frac
        for row, bo in zip(w, b, strict=True):
            if bo / lsb != np.floor(bo / lsb):
                return False
            for wj, s in zip(row, steps, strict=True):
                if wj != 0 and (wj * s) / lsb != np.floor((wj * s) / lsb):
                    return False
            if abs(bo) + float(np.abs(row) @ xs) > min(-acc.min_value, acc.max_value):
                return False
        return True

    # ----- the ops
    def dense(self, ly: Dense) -> None:
        x = self.read(ly.inputs)
        consts = [ly.weight] + ([ly.bias] if ly.bias is not None else [])
        b = None if ly.bias is None else values(ly.bias)
        acc = self.dot(values(ly.weight), b, x, ly.accum, ly.name, consts)
        y = self.precision(ly.output)
        self.env[ly.output] = [cast(a.relu() if ly.activation == "relu" else a, y, ly.name) for a in acc]

    def conv1d_stream(self, ly: Conv1DStream) -> None:
        x = self.read(ly.inputs)
        length = (ly.kernel_size - 1) * ly.dilation + 1
        old = self.env[ly.buffer]
        buf = []
        for i in range(ly.c_in):
            buf += old[i * length + 1 : (i + 1) * length] + [x[i]]
        self.env[ly.buffer] = buf
        taps = [buf[i * length + j * ly.dilation] for i in range(ly.c_in) for j in range(ly.kernel_size)]
        w = values(ly.weight).reshape(ly.c_out, ly.c_in * ly.kernel_size)
        acc = self.dot(w, values(ly.bias), taps, ly.accum, ly.name, [ly.weight, ly.bias])
        y = self.precision(ly.output)
        self.env[ly.output] = [cast(a.relu() if ly.activation == "relu" else a, y, ly.name) for a in acc]

    def pid(self, ly: PID) -> None:
        (e,) = self.read(ly.inputs)
        integral, prev = self.env[ly.integral][0], self.env[ly.prev_error][0]
        ip = self.precision(ly.integral)
        gp, gi, gd = (float(g) for g in values(ly.gains))
        lim = float(values(ly.integral_limit)[0])
        cand = cast((integral + e).min_of(lim).max_of(-lim), ip, ly.name)
        acc = cast(e * gp, ly.accum, ly.name)
        acc = cast(acc + cand * gi, ly.accum, ly.name)
        acc = cast(acc + (e - prev) * gd, ly.accum, ly.name)
        y = self.precision(ly.output)
        u = cast(-acc, y, ly.name)
        bound = float(self.ir.output.bound_raw) * 2.0 ** -Precision.parse(self.ir.output.precision).frac
        keep = _select_negative(u + bound, integral, _select_negative(bound - u, integral, cand))
        self.env[ly.integral] = [keep]
        self.env[ly.prev_error] = [e]
        self.env[ly.output] = [u]

    def clip(self, ly: Clip) -> None:
        lo, hi = (float(v) for v in values(ly.bounds))
        y = self.precision(ly.output)
        self.env[ly.output] = [cast(v.min_of(hi).max_of(lo), y, ly.name) for v in self.read(ly.inputs)]

    def gru(self, ly: GRU) -> None:
        x, h = self.read(ly.inputs), self.env[ly.output]
        n = ly.hidden
        ax = self.dot(values(ly.w_ih), values(ly.b_ih), x, ly.accum, ly.name, [ly.w_ih, ly.b_ih])
        ah = self.dot(values(ly.w_hh), values(ly.b_hh), h, ly.accum, ly.name, [ly.w_hh, ly.b_hh])
        p = Precision.parse(ly.activation)
        sig, tanh = self.ir.table(ly.sigmoid), self.ir.table(ly.tanh)
        r = [lookup(sig, cast(ax[i] + ah[i], p, ly.name)) for i in range(n)]
        z = [lookup(sig, cast(ax[n + i] + ah[n + i], p, ly.name)) for i in range(n)]
        nn = [lookup(tanh, cast(ax[2 * n + i] + r[i] * ah[2 * n + i], p, ly.name)) for i in range(n)]
        s = self.precision(ly.output)
        self.env[ly.output] = [cast(nn[i] + z[i] * (h[i] - nn[i]), s, ly.name) for i in range(n)]

    def output(self) -> Any:
        o = self.ir.output
        p = Precision.parse(o.precision)
        bound = float(o.bound_raw) * 2.0**-p.frac
        a = cast(self.env[o.source][0].min_of(bound).max_of(-bound), p, "output")
        if o.feedback:
            self.env[o.feedback] = [a]
        return a


def lookup(tb: Table, x: Any) -> Any:
    """IR.md section 5: k = raw(index_precision(x + R)); value = values[k]."""
    ip = Precision.parse(tb.index_precision)
    idx = cast(x + float(tb.range), ip, tb.name)
    step = 2.0 * float(tb.range) / tb.size
    vals = values(tb.values).reshape(-1)
    if idx.low == idx.high:  # a constant index: the table's one entry
        return idx.from_const(Decimal(float(vals[int(round(float(idx.low) / step))])), idx.hwconf, 1)
    return idx.lookup(vals, original_qint=(0.0, (tb.size - 1) * step, step))


def state_tensors(ir: IR) -> list[str]:
    return [t.name for t in ir.tensors if t.role == "state"]


def refuse(ir: IR) -> None:
    """One line for an op this backend has no trace of (the float observer)."""
    for ly in ir.layers:
        if not hasattr(Tick, ly.op) or ly.op == "output":
            raise SpillHlsError(
                f"backend rtl cannot build op {ly.op!r} ({ly.name}): its arithmetic is not fixed point "
                "(da4ml traces fixed-point programs); convert it with --backend vitis or oneapi"
            )


def trace(ir: IR) -> Traced:
    """The da4ml program of one tick of `ir`."""
    refuse(ir)
    t = _da()
    inp = Precision.parse(ir.input_precision)
    ports: list[tuple[str, int, Precision]] = [(SAMPLE, 0, inp)]
    for name in state_tensors(ir):
        p = Precision.parse(ir.tensor(name).precision)
        ports += [(name, i, p) for i in range(ir.tensor(name).size)]
    k, i, f = (np.array([kif(p)[j] for _, _, p in ports]) for j in range(3))
    xs = t.FixedVariableArray.from_kif(k, i, f)
    v = list(xs._vars.ravel())
    tick = Tick(ir)
    for (name, _, _), var in zip(ports, v, strict=True):
        tick.env.setdefault(name, []).append(var)
    s = tick.env.pop(SAMPLE)[0]
    tick.env["e"] = [cast(s - 1.0, inp, "input")]
    op: Op
    for op in ir.layers:
        getattr(tick, op.op)(op)
    action = tick.output()
    out_ports: list[tuple[str, int, Precision]] = [("action", 0, Precision.parse(ir.output.precision))]
    outs = [action]
    for name in state_tensors(ir):
        p = Precision.parse(ir.tensor(name).precision)
        out_ports += [(name, j, p) for j in range(ir.tensor(name).size)]
        outs += tick.env[name]
    comb = t.comb_trace(v, outs, keep_dead_inputs=True)
    return Traced(comb, ports, out_ports)
