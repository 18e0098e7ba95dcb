"""The estimator's primitives: timing and resource constants, the multiplier, ROM and table costs,
the cycle count of a sequential path, and the tally of one layer, shared by every op's rule
(estimate/ops/<op>.py) in both layouts (spill-hls's kernels and hls4ml's, estimate/hls4ml.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from spill_hls.errors import SpillHlsError
from spill_hls.estimate.csd import CSD_DSP_DIGITS, classify
from spill_hls.hls.backends import backend_unit
from spill_hls.ir import IR, Const, Op, Table
from spill_hls.ir.precision import Precision
from spill_hls.targets.parts import Family, Part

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


class CyclePath:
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


class Ctx:
    """What every layer estimate needs: the IR, the part and the clock."""

    def __init__(self, ir: IR, part: Part, clock_uncertainty: float = CLOCK_UNCERTAINTY) -> None:
        self.ir = ir
        self.part = part
        self.fam = part.family
        self.usable = ir.target.clock_period_ns * (1.0 - clock_uncertainty)
        self.backend = backend_unit(ir.target.backend)

    def mult(self, path: CyclePath, a: int, b: int) -> None:
        """Append one product to a path: a pipelined DSP (clocked), or a LUT multiplier (combinational)."""
        dsp, _ = mult_cost(a, b, self.fam)
        if dsp == 0:
            path.comb(0.6 + 0.1 * max(a, b))
        else:
            tiles = max(1, math.ceil(dsp))
            path.clocked(max(1, math.ceil((T_DSP_NS + (tiles - 1) * T_CASCADE_NS) / self.usable)))


@dataclass
class Acc:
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


def matvec(
    c: Ctx,
    acc: Acc,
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
    weights' raw words they are costed by value (`constant_matvec`)."""
    issue = math.ceil(products / m)  # uses of each multiplier per tick
    if issue == 1 and raw is not None:
        return constant_matvec(c, acc, raw, n_in, n_out, w_w, w_x, w_acc, label)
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
    path = CyclePath(c.usable)
    path.clocked(1)  # the first ROM read
    c.mult(path, w_w, w_x)
    path.clocked(issue - 1)  # the remaining products, one per cycle (II = 1)
    per_out = max(1, math.ceil(n_in / issue))  # products of one output summed in the same cycle
    for _ in range(max(1, math.ceil(math.log2(per_out + 1)))):
        path.comb(t_add(w_acc))
    return path.total()


def constant_matvec(
    c: Ctx, acc: Acc, raw: list[int], n_in: int, n_out: int, w_w: int, w_x: int, w_acc: int, label: str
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
    path = CyclePath(c.usable)
    if cp.dsp and dsp_each > 0:
        c.mult(path, w_w, w_x)
    elif cp.nonzero:
        path.comb(t_add(w_acc))  # a shift-add
    deepest = max(cp.terms_per_row, default=0)
    for _ in range(math.ceil(math.log2(deepest + 1)) if deepest else 0):  # the tree, bias included
        path.comb(t_add(w_acc))
    return path.total()


def lookups(c: Ctx, acc: Acc, table: Table, n: int, path: CyclePath | None) -> None:
    """n parallel lookups of a table: copies for the ports, index logic per lookup, its cycles."""
    vf = table.values.precision
    fi = table.input_precision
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


def finish(name: str, op: str, acc: Acc, path: CyclePath) -> LayerEstimate:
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


def weight_layer(
    c: Ctx, acc: Acc, ly: Op, weight: Const, accum: Precision, activation: str, n_in: int, n_out: int
) -> LayerEstimate:
    """A layer of weights (dense, a convolution's newest output): its matrix-vector product on the
    multipliers the backend's schedule builds, then its activation into the result register."""
    x = c.ir.tensor(ly.inputs[0]).precision
    w = weight.precision
    a = accum
    out = c.ir.tensor(ly.output).precision
    cycles = matvec(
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
        weight.raw,
    )
    path = CyclePath(c.usable)
    path.cycles = cycles
    if activation == "relu":
        acc.lut += n_out * out.width
        path.comb(T_MUX_NS)
    acc.ff += n_out * out.width
    return finish(ly.name, ly.op, acc, path)
