"""Latency and resource estimates of a converted controller, from the IR alone (no vendor tool).

The model follows the kernels in hls_templates/firmware/kernels.h as the pragmas build them, with
the multipliers the backend's schedule builds (hls/backends: Vitis's pipeline shares them as the
reuse factor asks, oneAPI's loop unrolls may build fewer, and the estimate says where):
- a matrix-vector product of P products at reuse factor R runs on M = ceil(P / R) multipliers,
  each used ceil(P / M) times in successive cycles; its weights sit in M ROM banks (the cyclic
  ARRAY_PARTITION), each read once a cycle;
- element-wise products (the GRU's gate mixing) read registers, not ROM banks, so nothing
  serialises them: one multiplier each (as the public hls4ml anchor shows: 3H of them there);
- every table lookup in the unrolled gate loop has its own ROM port: a dual-port copy of the
  table per two lookups (the anchor's 64 + 32 sigmoid/tanh BRAMs for H = 64 show this);
- layers run one after another in the top function, which is called once per 100 us tick.
A multiplier whose operands fit one DSP (27x18 signed on a DSP48E2) costs one, wider ones
cascade several, and a product with an operand narrower than NARROW_BITS is built from LUTs.
At reuse factor 1 every weight is a constant of its product and is costed by value (csd.py):
fabric adder trees, no ROM, no register per product. Each constant is either a physical figure
(stated) or calibrated to the public anchor in DESIGN.md (said so where it is);
bench/bench_estimate.py states the error against it and against the public reports of
tests/data/synthesis_reports.json (bands.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any, TypeVar

from spill_hls.errors import SpillHlsError
from spill_hls.estimate.bands import ERROR_BANDS
from spill_hls.estimate.csd import CSD_DSP_DIGITS, classify
from spill_hls.estimate.parts import Family, Part, lookup_part
from spill_hls.hls.backends import backend_unit
from spill_hls.ir import IR, Op, Table
from spill_hls.ir.ops.clip import Clip
from spill_hls.ir.ops.conv1d_stream import Conv1DStream
from spill_hls.ir.ops.dense import Dense
from spill_hls.ir.ops.gru import GRU
from spill_hls.ir.ops.observer import Observer
from spill_hls.ir.ops.pid import PID
from spill_hls.ir.precision import Precision

_F = TypeVar("_F", bound=Callable[..., Any])

BUDGET_US = 100.0

# ----- timing (ns); cycles come from these at the IR's clock
#: Vitis HLS's default clock uncertainty: the scheduler fills only 73 % of each period.
CLOCK_UNCERTAINTY = 0.27
#: One DSP multiply, combinational through the DSP (UltraScale+ -2 data-sheet order of magnitude).
T_DSP_NS = 2.9
#: Each further DSP of a cascade (PCOUT -> PCIN plus its post-adder).
T_CASCADE_NS = 1.0
#: Fabric adder: LUT plus carry chain (CARRY8: about 0.1 ns per 8 bits) plus routing.
T_ADD_BASE_NS, T_ADD_PER_BIT_NS = 0.5, 0.015
#: A 2:1 multiplexer level (saturation, clamp, ReLU).
T_MUX_NS = 0.35
#: Top-level handshake (ap_ctrl_hs start -> first state, done/ap_vld register): 2 cycles.
TOP_OVERHEAD_CYCLES = 2

# ----- resources
#: Products with an operand narrower than this go to LUTs (Vivado/Vitis default mapping).
NARROW_BITS = 9
#: A ROM bank of at most this many bits is distributed ROM (LUTs); above it a block RAM. At 1 Kbit a
#: bank (64 x 16) takes 16 LUT6s, far less silicon than an 18 Kbit block it would fill to 6 %.
DISTRIBUTED_MAX_BITS = 1024
#: Operand routing and control of a shared multiplier, per operand bit and per doubling of its reuse
#: (HLS's input multiplexers and schedule registers). CALIBRATED to the anchor's 56k LUT; the
#: physical parts (adders, LUT multipliers, ROMs, table indexing) are counted explicitly.
LUT_PER_SHARED_OPERAND_BIT = 0.51
#: Control FSM of one layer (its start/done and loop counters), LUT and FF each.
LAYER_CONTROL = 40


@dataclass
class LayerEstimate:
    """One layer's share: its physical multipliers, resources and cycles."""

    name: str
    op: str
    multipliers: int
    dsp: int
    lut: int
    ff: int
    bram: int
    lutram: int  # LUTs that hold ROM contents (weights, tables); included in `lut`
    cycles: int
    notes: list[str] = field(default_factory=list)


@dataclass
class Estimate:
    """The whole controller on `part` at `clock_period_ns`, against the tick budget."""

    name: str
    part: str
    family: str
    units: dict[str, str]
    clock_period_ns: float
    layers: list[LayerEstimate]
    latency_cycles: int
    latency_us: float
    budget_us: float
    dsp: int
    lut: int
    ff: int
    bram: int
    lutram: int
    available: dict[str, int]
    share: dict[str, float]
    fits_latency: bool
    fits_resources: bool
    #: ops whose rules have no measured error (no public synthesis to compare with): the error
    #: bands of the fixed-point rules do not apply to them
    uncalibrated: list[str] = field(default_factory=list)
    #: what the backend does not build as the IR asks (its schedule's words): costed as built
    unbuilt: list[str] = field(default_factory=list)

    @property
    def fits(self) -> bool:
        return self.fits_latency and self.fits_resources

    @property
    def bram18k(self) -> int | None:
        return self.bram if self.units["bram"] == "BRAM18K" else None


# ----- primitives
def add_width(a: Precision, b: Precision) -> int:
    """Width of a + b (or a - b) as ap_fixed computes it in full precision."""
    integer = max(a.integer, b.integer) + 1
    return max(a.frac, b.frac) + integer


def mult_cost(a: int, b: int, family: Family) -> tuple[float, int]:
    """(DSP blocks, LUTs) of one a x b-bit signed multiplier; DSPs may be 0.5 (a shared Intel block)."""
    if min(a, b) < NARROW_BITS:
        # array multiplier in fabric: about one LUT6 per two partial-product bits, plus the adder rows
        return 0.0, math.ceil(a * b / 2 + max(a, b))
    if family.dsp_pair is not None:
        pa, pb = family.dsp_pair
        if (a <= pa and b <= pb) or (a <= pb and b <= pa):
            return 0.5, 0
    return float(dsp_tiles(a, b, family)), 0


def dsp_tiles(a: int, b: int, family: Family) -> int:
    """DSPs of an a x b signed product: the top tile keeps the sign, lower tiles are unsigned (w - 1 bits)."""
    da, db = family.dsp_a, family.dsp_b

    def tiles(x: int, y: int) -> int:
        return max(1, math.ceil((x - 1) / (da - 1))) * max(1, math.ceil((y - 1) / (db - 1)))

    return min(tiles(a, b), tiles(b, a))


def bram_blocks(depth: int, width: int, family: Family) -> int:
    """Blocks for a depth x width memory, choosing the family's best aspect ratio."""
    return min(math.ceil(depth / d) * math.ceil(width / w) for d, w in family.bram_configs)


def rom_cost(depth: int, width: int, family: Family) -> tuple[int, int]:
    """(blocks, LUTs) of one ROM bank; a one-word bank is a constant folded into the logic."""
    if depth <= 1:
        return 0, 0
    if depth * width <= DISTRIBUTED_MAX_BITS:
        lut6 = math.ceil(depth / 64) * width
        if depth > 64:  # F7/F8 muxes cover 4 LUTs; more need another LUT level per bit
            lut6 += width * math.ceil((math.ceil(depth / 64) - 1) / 3)
        return 0, lut6
    return bram_blocks(depth, width, family), 0


class _Path:
    """Cycles along one sequential path: combinational delays chain into a cycle until it is full."""

    def __init__(self, usable_ns: float) -> None:
        if not usable_ns > 0 or not math.isfinite(usable_ns):
            raise SpillHlsError(f"estimate: usable clock period must be finite and > 0 ns, got {usable_ns:g}")
        self.usable = usable_ns
        self.cycles = 0
        self.t = 0.0

    def comb(self, ns: float) -> None:
        if self.t > 0 and self.t + ns > self.usable:
            self.cycles += 1
            self.t = 0.0
        if ns > 1000 * self.usable:
            # Whole cycles in one step: a tiny clock period would otherwise loop ns / usable times.
            rest = math.fmod(ns, self.usable) or self.usable  # in (0, usable]
            self.cycles += round((ns - rest) / self.usable)
            ns = rest
        while ns > self.usable:  # an operation longer than a cycle is pipelined by the scheduler
            self.cycles += 1
            ns -= self.usable
        self.t += ns

    def clocked(self, n: int) -> None:
        """A registered primitive (ROM read, pipelined DSP): close the cycle, then n cycles."""
        self.close()
        self.cycles += n

    def close(self) -> None:
        if self.t > 0:
            self.cycles += 1
            self.t = 0.0

    def total(self) -> int:
        return self.cycles + (1 if self.t > 0 else 0)


def t_add(width: int) -> float:
    return T_ADD_BASE_NS + T_ADD_PER_BIT_NS * width


class _Ctx:
    """What every layer estimate needs: the IR, the part and the clock."""

    def __init__(self, ir: IR, part: Part, clock_uncertainty: float = CLOCK_UNCERTAINTY) -> None:
        self.ir = ir
        self.part = part
        self.fam = part.family
        self.usable = ir.target.clock_period_ns * (1.0 - clock_uncertainty)
        self.backend = backend_unit(ir.target.backend)

    def mult(self, path: _Path, a: int, b: int) -> None:
        """Append one product to a path: a pipelined DSP (clocked), or a LUT multiplier (combinational)."""
        dsp, _ = mult_cost(a, b, self.fam)
        if dsp == 0:
            path.comb(0.6 + 0.1 * max(a, b))
        else:
            tiles = max(1, math.ceil(dsp))
            path.clocked(max(1, math.ceil((T_DSP_NS + (tiles - 1) * T_CASCADE_NS) / self.usable)))


@dataclass
class _Acc:
    """Resource tally of one layer (DSPs kept fractional until the layer is summed)."""

    multipliers: int = 0
    dsp: float = 0.0
    lut: float = 0.0
    ff: float = 0.0
    bram: int = 0
    lutram: int = 0
    notes: list[str] = field(default_factory=list)

    def multipliers_of(self, n: int, a: int, b: int, fam: Family) -> None:
        dsp, lut = mult_cost(a, b, fam)
        self.multipliers += n
        self.dsp += n * dsp
        self.lut += n * lut
        self.ff += n * (a + b)  # the product's pipeline register

    def rom(self, banks: int, depth: int, width: int, fam: Family) -> None:
        blocks, lut = rom_cost(depth, width, fam)
        self.bram += banks * blocks
        self.lut += banks * lut
        self.lutram += banks * lut


#: The estimate of a layer, by its op; each op's function registers itself with `_estimates`.
_LAYERS: dict[str, Callable[[_Ctx, Any], LayerEstimate]] = {}


def _estimates(*ops: str) -> Callable[[_F], _F]:
    """Registers the decorated function as the estimate of the layers of `ops`."""

    def register(fn: _F) -> _F:
        for op in ops:
            _LAYERS[op] = fn
        return fn

    return register


def _matvec(
    c: _Ctx,
    acc: _Acc,
    products: int,
    n_in: int,
    n_out: int,
    m: int,
    w_w: int,
    w_x: int,
    w_acc: int,
    label: str,
    raw: list[int] | None = None,
) -> int:
    """A product of a weight ROM with an input vector into n_out accumulators on m multipliers;
    returns its cycles. One-word banks (m = products: reuse factor 1) hold constants: with the
    weights' raw words they are costed by value (`_constant_matvec`)."""
    issue = math.ceil(products / m)  # uses of each multiplier per tick
    if issue == 1 and raw is not None:
        return _constant_matvec(c, acc, raw, n_in, n_out, w_w, w_x, w_acc, label)
    acc.multipliers_of(m, w_w, w_x, c.fam)
    acc.rom(m, issue, w_w, c.fam)
    # accumulators: one register per output; a fabric adder per multiplier unless the DSP's own
    # 48-bit post-adder accumulates (single-DSP product, accumulator within 48 bits)
    dsp, _ = mult_cost(w_w, w_x, c.fam)
    in_dsp = c.fam.vendor == "xilinx" and dsp == 1.0 and w_acc <= 48
    acc.ff += n_out * w_acc
    if not in_dsp:
        acc.lut += m * w_acc
    if issue > 1:
        acc.lut += LUT_PER_SHARED_OPERAND_BIT * (w_w + w_x) * math.ceil(math.log2(issue)) * m
    acc.notes.append(f"{label}: {products} products on {m} multipliers x {issue} cycles ({w_w}x{w_x} bit)")
    path = _Path(c.usable)
    path.clocked(1)  # the first ROM read
    c.mult(path, w_w, w_x)
    path.clocked(issue - 1)  # the remaining products, one per cycle (II = 1)
    per_out = max(1, math.ceil(n_in / issue))  # products of one output summed in the same cycle
    for _ in range(max(1, math.ceil(math.log2(per_out + 1)))):
        path.comb(t_add(w_acc))
    return path.total()


def _constant_matvec(
    c: _Ctx, acc: _Acc, raw: list[int], n_in: int, n_out: int, w_w: int, w_x: int, w_acc: int, label: str
) -> int:
    """Constant weights (reuse factor 1): each product by its CSD digits (csd.py); the sums are fabric
    adder trees (one accumulator-wide adder per non-zero term, bias included), registered once at the
    layer's result; no ROM, so no read cycle. The published reuse-factor-1 modules show this: about
    accumulator-width LUTs per product (D3: 27050 LUT for 1280 products at 18 bit) and no register per
    product in the Resource strategy."""
    cp = classify(raw, n_out, n_in)
    dsp_each, _ = mult_cost(w_w, w_x, c.fam)
    acc.multipliers += cp.dsp
    if dsp_each > 0:
        acc.dsp += cp.dsp * dsp_each
    else:  # a narrow operand: even a 3-digit constant is cheaper as adders
        acc.lut += cp.dsp * 2 * w_acc
    acc.lut += cp.shift_adds * w_acc + sum(cp.terms_per_row) * w_acc
    acc.ff += n_out * w_acc
    acc.notes.append(
        f"{label}: {n_in * n_out} constant products: {cp.dsp} on DSPs (>= {CSD_DSP_DIGITS} CSD digits), "
        f"{cp.shift_adds} shift-adds, {cp.shifts} shifts, {cp.zeros} zeros; fabric adder trees"
    )
    path = _Path(c.usable)
    if cp.dsp and dsp_each > 0:
        c.mult(path, w_w, w_x)
    elif cp.nonzero:
        path.comb(t_add(w_acc))  # a shift-add
    deepest = max(cp.terms_per_row, default=0)
    for _ in range(math.ceil(math.log2(deepest + 1)) if deepest else 0):  # the tree, bias included
        path.comb(t_add(w_acc))
    return path.total()


def _lookups(c: _Ctx, acc: _Acc, table: Table, n: int, path: _Path | None) -> None:
    """n parallel lookups of a table: copies for the ports, index logic per lookup, its cycles."""
    vf = Precision.parse(table.values.precision)
    fi = Precision.parse(table.input_precision)
    index_bits = table.size.bit_length() - 1
    copies = math.ceil(n / 2)
    acc.rom(copies, table.size, vf.width, c.fam)
    acc.lut += n * (fi.width + 2 * index_bits)  # x + range, then the saturating clamp of the index
    acc.ff += n * vf.width
    acc.notes.append(f"{table.name}: {n} lookups, {copies} dual-port copies of {table.size} x {vf.width} bit")
    if path is not None:
        path.comb(t_add(fi.width))
        path.comb(T_MUX_NS)
        path.clocked(1)


@_estimates("dense", "conv1d_stream")
def _dense(c: _Ctx, ly: Dense | Conv1DStream) -> LayerEstimate:
    acc = _Acc()
    x = Precision.parse(c.ir.tensor(ly.inputs[0]).precision)
    w = Precision.parse(ly.weight.precision)
    a = Precision.parse(ly.accum)
    out = Precision.parse(c.ir.tensor(ly.output).precision)
    if isinstance(ly, Dense):
        n_in, n_out = ly.n_in, ly.n_out
    else:
        n_in, n_out = ly.c_in * ly.kernel_size, ly.c_out
        acc.ff += ly.c_in * ly.buffer_length * x.width  # the line buffer: complete partition -> registers
    cycles = _matvec(
        c,
        acc,
        ly.products(),
        n_in,
        n_out,
        c.backend.schedule(ly).multipliers[0],
        w.width,
        x.width,
        a.width,
        ly.name,
        ly.weight.raw,
    )
    path = _Path(c.usable)
    path.cycles = cycles
    if ly.activation == "relu":
        acc.lut += n_out * out.width
        path.comb(T_MUX_NS)
    acc.ff += n_out * out.width
    return _finish(ly.name, ly.op, acc, path)


def gru_widths(ir: IR, ly: GRU) -> tuple[Precision, Precision, Precision, Precision]:
    """A GRU's input, state, weight and accumulator precisions."""
    texts = (ir.tensor(ly.inputs[0]).precision, ir.tensor(ly.output).precision, ly.w_ih.precision, ly.accum)
    x, st, w, a = (Precision.parse(t) for t in texts)
    return x, st, w, a


@_estimates("gru")
def _gru(c: _Ctx, ly: GRU) -> LayerEstimate:
    acc = _Acc()
    h = ly.hidden
    x, st, w, a = gru_widths(c.ir, ly)
    act = Precision.parse(ly.activation)
    tab = Precision.parse(ly.table)
    m_ih, m_hh = c.backend.schedule(ly).multipliers
    # the two matrix-vector products run side by side (independent)
    cyc_ih = _matvec(
        c,
        acc,
        ly.products_ih(),
        ly.n_in,
        3 * h,
        m_ih,
        w.width,
        x.width,
        a.width,
        "W_ih x",
        ly.w_ih.raw,
    )
    cyc_hh = _matvec(
        c,
        acc,
        ly.products_hh(),
        h,
        3 * h,
        m_hh,
        w.width,
        st.width,
        a.width,
        "W_hh h",
        ly.w_hh.raw,
    )
    path = _Path(c.usable)
    path.cycles = max(cyc_ih, cyc_hh)
    # r, z: pre-activation adds (2H), sigmoid lookups (2H)
    acc.lut += 2 * h * add_width(a, a)
    acc.ff += 3 * h * act.width
    path.comb(t_add(a.width))
    sig, tanh = c.ir.table(ly.sigmoid), c.ir.table(ly.tanh)
    _lookups(c, acc, sig, 2 * h, path)
    # n = tanh(ax_n + r * ah_n): H products table x accum, H adds, H tanh lookups
    acc.multipliers_of(h, tab.width, a.width, c.fam)
    acc.lut += h * a.width
    c.mult(path, tab.width, a.width)
    path.comb(t_add(a.width))
    _lookups(c, acc, tanh, h, path)
    # h' = n + z * (h - n): H subtractions, H products table x (state - table), H adds
    d = add_width(st, tab)
    acc.lut += h * d + h * st.width
    acc.multipliers_of(h, tab.width, d, c.fam)
    path.comb(t_add(d))
    c.mult(path, tab.width, d)
    path.comb(t_add(st.width))
    acc.ff += h * st.width  # the hidden state, registers
    acc.notes.append(
        f"gate mixing: {2 * h} element-wise products (r*ah_n: {tab.width}x{a.width}, "
        f"z*(h-n): {tab.width}x{d} bit), one multiplier each"
    )
    return _finish(ly.name, ly.op, acc, path)


@_estimates("pid")
def _pid(c: _Ctx, ly: PID) -> LayerEstimate:
    acc = _Acc()
    e = Precision.parse(c.ir.tensor(ly.inputs[0]).precision)
    st = Precision.parse(c.ir.tensor(ly.integral).precision)
    g = Precision.parse(ly.gains.precision)
    a = Precision.parse(ly.accum)
    out = Precision.parse(c.ir.tensor(ly.output).precision)
    de = e.width + 1
    for wx in (e.width, st.width, de):
        acc.multipliers_of(1, g.width, wx, c.fam)
    s = add_width(st, e)
    # integrator add, its clamp (2 compares + mux), e - prev_e, two accumulator adds, the negation,
    # the anti-windup compares against the bound
    acc.lut += s + 3 * st.width + de + 2 * a.width + out.width + 2 * out.width
    acc.ff += st.width + e.width + out.width
    path = _Path(c.usable)
    path.comb(t_add(s))
    path.comb(t_add(s))
    path.comb(T_MUX_NS)
    c.mult(path, g.width, max(e.width, st.width, de))
    path.comb(t_add(a.width))
    path.comb(t_add(a.width))
    path.comb(t_add(out.width))
    path.comb(t_add(out.width))
    acc.notes.append(f"three gain products, one multiplier each, pipelined at II = {ly.reuse_factor}")
    return _finish(ly.name, ly.op, acc, path)


@_estimates("clip")
def _clip(c: _Ctx, ly: Clip) -> LayerEstimate:
    acc = _Acc()
    x = Precision.parse(c.ir.tensor(ly.inputs[0]).precision)
    y = Precision.parse(c.ir.tensor(ly.output).precision)
    w = add_width(x, y)  # the compares align x and the bounds
    # per entry: two compares against lo and hi (in parallel), then a three-way mux into y
    acc.lut += ly.n_in * (2 * w + y.width)
    acc.ff += ly.n_in * y.width
    path = _Path(c.usable)
    path.comb(t_add(w))
    path.comb(T_MUX_NS)
    acc.notes.append(f"clamp of {ly.n_in} entries to [lo, hi]: two {w}-bit compares and a mux each, no DSP")
    return _finish(ly.name, ly.op, acc, path)


#: Vitis HLS's single-precision operators, (DSP, FF, LUT, pipeline stages), as its csynth reports
#: list them: fmul "max_dsp" 3 DSP, 143 FF, 321 LUT, 4 stages and fadd "full_dsp" 2 DSP, 205 FF,
#: 390 LUT, 5 stages (the Instance section of a public csynth report of a float polynomial on
#: xc7z020 at 10 ns, the "hwdesign" HLS pipelining demo; their names fmul_32ns_32ns_32_4_max_dsp_1
#: and fadd_32ns_32ns_32_5_full_dsp_1 recur unchanged in public UltraScale+ reports); fdiv and fsqrt
#: "no_dsp" 0 DSP, 16 stages (fdiv_32ns_32ns_32_16_no_dsp_1, fsqrt_32ns_32ns_32_16_no_dsp_1 in public
#: reports; their fabric cost was not found in a public report and is not counted). Not calibrated
#: against a synthesis of the observer itself.
FMUL, FADD = (3, 143, 321, 4), (2, 205, 390, 5)
#: Ops whose estimate has no measured error (verify and format_estimate say so instead of a band).
UNCALIBRATED = frozenset({"observer"})
#: Why each uncalibrated item has no error band: an op, or the part's vendor.
#: (The rules are calibrated on public Vitis reports only: no public Intel Quartus or oneAPI hls4ml
#: synthesis report with figures was found.)
INTEL_PART = "Intel part"  #: the uncalibrated item an Intel part adds (no error bands at all)
UNCALIBRATED_WHY = {
    "observer": "float32 operators from public csynth reports",
    INTEL_PART: "no public Intel synthesis report to calibrate on",
}


#: What format_estimate says under the table: the error row's meaning, or why an Intel part has none.
_BANDS_NOTE = (
    "Every figure above is an estimate. The error row is the estimator's measured |estimate / published",
    "- 1| on public hls4ml synthesis reports (tests/data/synthesis_reports.json: 9 GRU cells, 13 dense",
    "layers, estimated in its hls4ml layout; bench/results/estimate.md). No synthesis of spill-hls's own",
    "kernels is published, so the row covers the estimator's rules, not this kernel's structure.",
)
_INTEL_NOTE = (
    "Every figure above is an estimate by rules calibrated on public Vitis hls4ml synthesis reports",
    "(bench/results/estimate.md), applied to this Intel part's DSP blocks and M20K; not measured.",
)


def uncalibrated_text(items: list[str]) -> str:
    """`items` with the reason each has no error band: "observer (...); Intel part (...)"."""
    return "; ".join(f"{k} ({UNCALIBRATED_WHY[k]})" for k in items)


FDIV_STAGES = FSQRT_STAGES = 16
#: The observer's dependent chain per hypothesis and tick, in operator latencies: the separatrix
#: (log: a division and 8 multiply-adds; a division and a square root), the innovation's square
#: root and division, log Phi (a division, 10 multiply-adds, a log and an exp) and the gap's exp
#: (8 multiply-adds), counted one after another: the hypotheses' chains do not overlap.
_LOG = FDIV_STAGES + 8 * (FMUL[3] + FADD[3])
_EXP = 8 * (FMUL[3] + FADD[3])
OBSERVER_CHAIN = _LOG + 2 * FDIV_STAGES + FSQRT_STAGES + FSQRT_STAGES + FDIV_STAGES
OBSERVER_CHAIN += FDIV_STAGES + 10 * (FMUL[3] + FADD[3]) + _LOG + _EXP + _EXP


@_estimates("observer")
def _observer(c: _Ctx, ly: Observer) -> LayerEstimate:
    acc = _Acc()
    (lanes,) = c.backend.schedule(ly).multipliers
    dsp = lanes * (FMUL[0] + FADD[0])
    acc.multipliers = lanes
    acc.dsp += dsp
    acc.ff += lanes * (FMUL[1] + FADD[1])
    acc.lut += lanes * (FMUL[2] + FADD[2])
    # state: the bank's covariances and means in RAM, the ramp in ROM; the small filters in registers
    words = ly.hypotheses * ly.n * ly.n + ly.hypotheses * ly.n
    acc.bram += bram_blocks(words, 32, c.fam)
    acc.rom(1, len(ly.ramp), 32, c.fam)
    acc.ff += 32 * (ly.float_state() - words)
    path = _Path(c.usable)
    path.clocked(math.ceil(ly.products() / lanes))  # each lane's share of the products, II = 1
    path.clocked(ly.hypotheses * 2 * OBSERVER_CHAIN)  # the bank's and the nowcast's chains
    acc.notes.append(
        f"float32: {ly.products():,} products a tick on {lanes} multiply-add lane(s) (fmul + fadd, "
        f"{FMUL[0] + FADD[0]} DSPs each) at II = 1, then {ly.hypotheses} hypotheses x 2 chains of "
        f"{OBSERVER_CHAIN} cycles (division, square root, log, exp); fdiv/fsqrt fabric not counted"
    )
    return _finish(ly.name, ly.op, acc, path)


def _finish(name: str, op: str, acc: _Acc, path: _Path) -> LayerEstimate:
    path.close()  # the layer's result is registered
    return LayerEstimate(
        name,
        op,
        acc.multipliers,
        math.ceil(acc.dsp),
        math.ceil(acc.lut) + LAYER_CONTROL,
        math.ceil(acc.ff) + LAYER_CONTROL,
        acc.bram,
        acc.lutram,
        path.total(),
        acc.notes,
    )


def _io_stage(c: _Ctx) -> LayerEstimate:
    """e = s - 1 at the input and the saturating clamp of the action at the output."""
    e = Precision.parse(c.ir.input_precision)
    o = Precision.parse(c.ir.output.precision)
    path = _Path(c.usable)
    path.comb(t_add(e.width))
    path.comb(t_add(o.width))  # clamp: two compares in parallel, then a mux
    path.comb(T_MUX_NS)
    path.close()
    lut = e.width + 3 * o.width
    ff = o.width + (o.width if c.ir.output.feedback else 0)
    return LayerEstimate(
        "io",
        "io",
        0,
        0,
        lut,
        ff + e.width,
        0,
        0,
        path.total() + TOP_OVERHEAD_CYCLES,
        ["input e = s - 1, output clamp, handshake"],
    )


#: The estimator's layouts: spill-hls's own kernels (kernels.h), or hls4ml's (hls4ml.py).
LAYOUTS = ("spill-hls", "hls4ml")


def layer_estimates(ir: IR, layers: list[Op] | None = None) -> tuple[list[LayerEstimate], LayerEstimate]:
    """The estimate (spill-hls's kernels) of each of `layers` (default: all of `ir`'s) and of the
    input/output stage, on `ir`'s part and clock: what `estimate` sums, asked per layer by the
    reuse search of convert/reuse.py."""
    c = _Ctx(ir, lookup_part(ir.target.part))
    chosen = list(ir.layers) if layers is None else layers
    unknown = [ly.op for ly in chosen if ly.op not in _LAYERS]
    if unknown:
        raise SpillHlsError(f"estimate: no estimate for op {unknown[0]!r}")
    return [_LAYERS[ly.op](c, ly) for ly in chosen], _io_stage(c)


def estimate(
    ir: IR,
    part: str | None = None,
    clock_period_ns: float | None = None,
    layout: str = "spill-hls",
    strategy: str = "Resource",
    clock_uncertainty: float | None = None,
    budget_us: float = BUDGET_US,
) -> Estimate:
    """Estimate cycles per tick and resources of `ir` on its target part (or `part`) and clock.

    layout "hls4ml" estimates the layers as hls4ml 1.0 would build them (its `strategy`, Vivado
    HLS's 12.5 % clock uncertainty unless `clock_uncertainty` says otherwise), without the top
    function's input/output stage: for comparing with an hls4ml design and its reports."""
    if layout not in LAYOUTS:
        raise SpillHlsError(f"estimate: layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    p = lookup_part(part if part is not None else ir.target.part)
    if clock_period_ns is not None and clock_period_ns != ir.target.clock_period_ns:
        from dataclasses import replace

        ir = replace(ir, target=replace(ir.target, clock_period_ns=float(clock_period_ns)))
    if layout == "hls4ml":
        from spill_hls.estimate import hls4ml

        unc = hls4ml.VIVADO_CLOCK_UNCERTAINTY if clock_uncertainty is None else clock_uncertainty
        c = _Ctx(ir, p, unc)
        layers = hls4ml.layer_estimates(c, list(ir.layers), strategy)
    else:
        c = _Ctx(ir, p, CLOCK_UNCERTAINTY if clock_uncertainty is None else clock_uncertainty)
        unknown = [ly.op for ly in ir.layers if ly.op not in _LAYERS]
        if unknown:
            raise SpillHlsError(f"estimate: no estimate for op {unknown[0]!r}")
        layers = [_LAYERS[ly.op](c, ly) for ly in ir.layers]
        layers.append(_io_stage(c))
    unbuilt = [] if layout == "hls4ml" else [n for ly in ir.layers for n in c.backend.schedule(ly).unbuilt]
    cycles = sum(ly.cycles for ly in layers)
    period = ir.target.clock_period_ns
    latency_us = cycles * period / 1000.0
    budget = float(budget_us)  # the loop's tick, never ir.json's
    totals = {k: sum(getattr(ly, k) for ly in layers) for k in ("dsp", "lut", "ff", "bram", "lutram")}
    fam = p.family
    lut_units = math.ceil(totals["lut"] / fam.luts_per_logic_unit)
    available = {"dsp": p.dsp, "lut": p.lut, "ff": p.ff, "bram": p.bram}
    used = {"dsp": totals["dsp"], "lut": lut_units, "ff": totals["ff"], "bram": totals["bram"]}
    share = {k: used[k] / available[k] for k in available}
    return Estimate(
        name=ir.name,
        part=p.name,
        family=fam.name,
        units={"dsp": fam.dsp_name, "lut": fam.lut_name, "bram": fam.bram_name},
        clock_period_ns=period,
        layers=layers,
        latency_cycles=cycles,
        latency_us=latency_us,
        budget_us=budget,
        dsp=used["dsp"],
        lut=used["lut"],
        ff=used["ff"],
        bram=used["bram"],
        lutram=math.ceil(totals["lutram"] / fam.luts_per_logic_unit),
        available=available,
        share=share,
        fits_latency=latency_us <= budget,
        fits_resources=all(v <= 1.0 for v in share.values()),
        uncalibrated=sorted({ly.op for ly in ir.layers if ly.op in UNCALIBRATED})
        + ([INTEL_PART] if fam.vendor == "intel" else []),
        unbuilt=unbuilt,
    )


def estimate_to_dict(est: Estimate) -> dict[str, Any]:
    """A JSON-ready dict: totals at the top level (verify's --json keys), layers below."""
    d = asdict(est)
    d["fits"] = est.fits
    d["bram18k"] = est.bram18k
    d["error_bands"] = {k: {"median": m, "worst": w, "reports": n} for k, (m, w, n) in ERROR_BANDS.items()}
    return d


def _row(cells: list[object]) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def format_estimate(est: Estimate) -> str:
    """A Markdown section: latency against the budget, then resources per layer and in total."""
    u = est.units
    ok = "fits" if est.fits_latency else "OVER BUDGET"
    lines = [
        f"Latency (estimate): {est.latency_cycles} cycles per tick at {est.clock_period_ns:g} ns = "
        f"{est.latency_us:.3f} us of the {est.budget_us:g} us budget ({ok}).",
        "",
        f"Resources on {est.part} ({est.family}; estimate, no vendor tool):",
        "",
        _row(
            [
                "layer",
                "op",
                "multipliers",
                u["dsp"],
                u["lut"],
                "FF",
                u["bram"],
                f"ROM in {u['lut']}",
                "cycles",
            ]
        ),
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for ly in est.layers:
        lines.append(
            _row([ly.name, ly.op, ly.multipliers, ly.dsp, ly.lut, ly.ff, ly.bram, ly.lutram, ly.cycles])
        )
    lines.append(
        _row(
            [
                "**total**",
                "",
                sum(ly.multipliers for ly in est.layers),
                f"**{est.dsp}**",
                f"**{est.lut}**",
                f"**{est.ff}**",
                f"**{est.bram}**",
                est.lutram,
                f"**{est.latency_cycles}**",
            ]
        )
    )
    sh = est.share
    lines.append(
        _row(
            [
                f"share of {est.part}",
                "",
                "",
                f"{100 * sh['dsp']:.1f} %",
                f"{100 * sh['lut']:.1f} %",
                f"{100 * sh['ff']:.1f} %",
                f"{100 * sh['bram']:.1f} %",
                "",
                "",
            ]
        )
    )

    def band(k: str) -> str:
        median, worst, _ = ERROR_BANDS[k]
        return f"{100 * median:.0f} % / {100 * worst:.0f} %"

    calibrated_part = INTEL_PART not in est.uncalibrated  # the bands are Vitis reports' only
    if calibrated_part:
        figures = [band(k) for k in ("dsp", "lut", "ff", "bram")]
        lines.append(_row(["error, median / worst", "", "", *figures, "", band("cycles")]))
    if est.uncalibrated:
        why = uncalibrated_text(est.uncalibrated)
        covered = "the error row does not cover it" if calibrated_part else "no error row"
        lines += ["", f"Not calibrated, so {covered}: {why}."]
    if est.unbuilt:
        lines += ["", "Not built as the IR asks (costed as built):", *(f"- {n}" for n in est.unbuilt)]
    lines += ["", *(_BANDS_NOTE if calibrated_part else _INTEL_NOTE)]
    if not est.fits_resources:
        over = ", ".join(k for k, v in sh.items() if v > 1.0)
        lines += ["", f"Does not fit {est.part}: {over} over 100 %."]
    return "\n".join(lines) + "\n"
