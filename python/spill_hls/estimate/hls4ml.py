"""The estimator's hls4ml-layout mode: the same primitives (DSP tiles, block-RAM aspect ratios, the
CSD rule for constants) applied to hls4ml 1.0's kernels instead of spill-hls's own, so that an
estimate can be compared with an hls4ml design, and so that a miss against a published hls4ml
report says whether the rules or the kernels differ (tests/test_estimate_reports.py).

hls4ml's kernels, as its nnet_utils headers build them (io_parallel, static GRU):
- dense, Resource strategy: M = ceil(n_in n_out / RF) multipliers (`multiplier_limit`) run RF
  cycles; the weights are ARRAY_RESHAPEd into RF-deep words of M * w bits (block RAM above
  1 Kbit, else LUT ROM); each multiplier reads its input through a multiplexer core unless
  RF = n_in (then the input index is the loop counter);
- dense at reuse factor 1: every weight a constant, folded by its CSD digits; Latency strategy
  registers every product (the `mult` array), Resource does not (at reuse factor > 1 the two are
  costed alike: no published Latency row has one);
- GRU (`gru_static`, one time step): W_ih and W_hh as two dense calls with their own reuse
  factors, side by side; sigmoid over 2H and tanh over H (one dual-port table copy per two
  lookups); gate mixing by 3H element-wise products accum x accum (r * h~, (1 - z) * n, z * h).
Constants below are either read from the published module reports (named so, with the rows) or
structural counts; tests/data/synthesis_reports.json holds the rows, bench/bench_estimate.py
prints the errors. The reports are Vivado HLS 2019.1/2019.2 (12.5 % clock uncertainty).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from spill_hls.errors import SpillHlsError
from spill_hls.estimate.csd import classify
from spill_hls.estimate.estimate import (
    DISTRIBUTED_MAX_BITS,
    LAYER_CONTROL,
    LayerEstimate,
    _Acc,
    _Ctx,
    _finish,
    _Path,
    bram_blocks,
    gru_widths,
    mult_cost,
    rom_cost,
    t_add,
)
from spill_hls.ir import Layer
from spill_hls.ir.ops.dense import Dense
from spill_hls.ir.ops.gru import GRU
from spill_hls.ir.precision import Precision

STRATEGIES = ("Resource", "Latency")

#: Vivado HLS's default clock uncertainty (12.5 % of the period): every report of the fixture
#: shows 0.62 ns at 5 ns.
VIVADO_CLOCK_UNCERTAINTY = 0.125
#: LUTs Vivado HLS 2019 reports for one of its multiplexer cores (`myproject_mux_*`: 32:1 to 256:1,
#: 15-18 bit) in the top-tagging and QuickDraw runs (D2, D9, D10, G1, G6, G7 modules). The same
#: cores are reported at 13 LUT in the flavour-tagging run and 25 in G8's, so the rows of those
#: runs come out high: a figure of the tool's estimate, not of the logic.
MUX_CORE_LUT = 273
#: The input registers' read multiplexers (`ap_phi_mux_data_*_V_read*`, two per input): LUTs per
#: input bit, from the Multiplexer section of the same module reports (D2: 2586 LUT for 64 inputs).
INPUT_MUX_LUT_PER_BIT = 2.5
#: LUTs per input bit of one table lookup (index arithmetic, clamp): 127-160 per lookup in the
#: sigmoid and tanh module reports of G1, G2, G5-G8 (16-20-bit inputs).
LOOKUP_LUT_PER_BIT = 8
#: The GRU cell's own gate logic beyond its dense and table modules, per hidden unit and accumulator
#: bit: LUT (adds, 1 - z) and registers (the gate pipeline). Read as the cell's report minus its
#: modules' in G1, G2, G5, G6 and G8 (LUT 5.1-7.8, FF 11.6-13.6 per unit and bit).
GRU_GLUE_LUT_PER_UNIT_BIT = 5
GRU_GLUE_FF_PER_UNIT_BIT = 12
#: Control of one module (FSM, loop counters): LUT and FF each.
MODULE_CONTROL = 100
#: Registers per DSP product of a reuse-factor-1 Resource dense (partial sums at the cycle cut):
#: 5.3-10 in the seven published modules (D3, D4, D5, G2's and G4's two); their median.
RF1_RESOURCE_FF_PER_DSP = 6.6
#: Cycles of a table lookup and of a gate product by family, as the module reports give them
#: (sigmoid/tanh instances: 1 cycle on UltraScale+, 2 on Virtex-7; the gate mixing around them,
#: three adds and two products: 4-6 cycles on UltraScale+ in G1, G2, G4-G8, 9 on Virtex-7 in G3, G9).
TABLE_CYCLES = {"UltraScale+": 1, "7-series": 2}
GATE_PRODUCT_CYCLES = {"UltraScale+": 1, "7-series": 3}
#: A reuse-factor-1 Resource dense is scheduled in one state (all seven published modules: 1 cycle).
RF1_RESOURCE_CYCLES = 1
#: Latency strategy: the products are registered, then the adder tree takes one cycle per this many
#: levels (G3's 6- and 20-input modules: 2 and 3 cycles; D11 and G3's 64-input head: 3).
LATENCY_TREE_LEVELS_PER_CYCLE = 4


def _family_key(c: _Ctx) -> str:
    return c.fam.name if c.fam.name in TABLE_CYCLES else "UltraScale+"


@dataclass(frozen=True)
class _Matvec:
    """One hls4ml dense call: sizes, reuse factor, operand and accumulator widths, raw weights."""

    label: str
    n_in: int
    n_out: int
    rf: int
    w_w: int
    w_x: int
    w_acc: int
    raw: list[int] | None


def _dense_module(c: _Ctx, acc: _Acc, mv: _Matvec, strategy: str) -> int:
    """One hls4ml dense call (nnet::dense_resource / dense_latency) into `acc`; returns its cycles."""
    if mv.rf == 1:
        return _dense_constant(c, acc, mv, strategy)
    n_in, n_out, rf, w_w, w_x, w_acc, label = mv.n_in, mv.n_out, mv.rf, mv.w_w, mv.w_x, mv.w_acc, mv.label
    products = n_in * n_out
    m = math.ceil(products / rf)
    dsp, lut = mult_cost(w_w, w_x, c.fam)
    acc.multipliers += m
    acc.dsp += m * dsp
    acc.lut += m * lut
    # ARRAY_RESHAPE: RF-deep words of m * w bits, BRAM above 1 Kbit (else LUT ROM)
    depth, width = rf, m * w_w
    if depth * width > DISTRIBUTED_MAX_BITS:
        acc.bram += bram_blocks(depth, width, c.fam)
    else:
        _, rom_lut = rom_cost(depth, width, c.fam)
        acc.lut += rom_lut
        acc.lutram += rom_lut
    muxes = 1 if rf == n_in else m
    acc.lut += max(m, n_out) * w_acc + muxes * MUX_CORE_LUT + INPUT_MUX_LUT_PER_BIT * w_x * n_in
    acc.lut += n_out * w_acc + MODULE_CONTROL
    acc.ff += m * w_acc + 2 * n_out * w_acc + 2 * n_in * w_x + MODULE_CONTROL
    acc.notes.append(
        f"{label}: {products} products on {m} multipliers x {rf} cycles, weights {depth} x "
        f"{width} bit words (ARRAY_RESHAPE)"
    )
    path = _Path(c.usable)
    path.clocked(1)  # the first weight word
    c.mult(path, w_w, w_x)
    path.clocked(rf - 1)
    path.comb(t_add(w_acc))
    return path.total()


def _dense_constant(c: _Ctx, acc: _Acc, mv: _Matvec, strategy: str) -> int:
    """Reuse factor 1: constants by their CSD digits (every product a DSP where the weights are unknown)."""
    n_in, n_out, w_w, w_x, w_acc, raw, label = mv.n_in, mv.n_out, mv.w_w, mv.w_x, mv.w_acc, mv.raw, mv.label
    if raw is None:
        dsp_products, shift_adds, terms = n_in * n_out, 0, n_in * n_out
    else:
        cp = classify(raw, n_out, n_in)
        dsp_products, shift_adds, terms = cp.dsp, cp.shift_adds, sum(cp.terms_per_row)
    dsp, lut = mult_cost(w_w, w_x, c.fam)
    acc.multipliers += dsp_products
    acc.dsp += dsp_products * dsp
    acc.lut += dsp_products * lut + shift_adds * w_acc + terms * w_acc + MODULE_CONTROL
    if strategy == "Latency":
        acc.ff += terms * w_acc + n_out * w_acc  # the registered `mult` array, then the result
    else:
        acc.ff += RF1_RESOURCE_FF_PER_DSP * dsp_products + n_out * w_acc
    acc.notes.append(
        f"{label}: {n_in * n_out} constant products, {dsp_products} on DSPs (CSD)"
        + ("" if raw is not None else ", weights unknown: every product a DSP")
    )
    if strategy != "Latency":
        return RF1_RESOURCE_CYCLES
    levels = math.ceil(math.log2(n_in + 1))
    return 1 + math.ceil(levels / LATENCY_TREE_LEVELS_PER_CYCLE)


def _dense(c: _Ctx, ly: Dense, strategy: str) -> LayerEstimate:
    acc = _Acc()
    x = Precision.parse(c.ir.tensor(ly.inputs[0]).precision)
    w = Precision.parse(ly.weight.precision)
    a = Precision.parse(ly.accum)
    mv = _Matvec(ly.name, ly.n_in, ly.n_out, ly.reuse_factor, w.width, x.width, a.width, ly.weight.raw)
    cycles = _dense_module(c, acc, mv, strategy)
    return _module(ly.name, ly.op, acc, cycles)


def _gru(c: _Ctx, ly: GRU, strategy: str) -> LayerEstimate:
    acc = _Acc()
    h = ly.hidden
    x, st, w, a = gru_widths(c.ir, ly)
    cyc_ih = _dense_module(
        c,
        acc,
        _Matvec("W_ih x", ly.n_in, 3 * h, ly.reuse_factor, w.width, x.width, a.width, ly.w_ih.raw),
        strategy,
    )
    cyc_hh = _dense_module(
        c, acc, _Matvec("W_hh h", h, 3 * h, ly.reuse_hh, w.width, st.width, a.width, ly.w_hh.raw), strategy
    )
    # tables: sigmoid over 2H, tanh over H, a dual-port copy per two lookups
    for tn, n in ((ly.sigmoid, 2 * h), (ly.tanh, h)):
        t = c.ir.table(tn)
        vf = Precision.parse(t.values.precision)
        fi = Precision.parse(t.input_precision)
        blocks, rom_lut = rom_cost(t.size, vf.width, c.fam)
        acc.bram += math.ceil(n / 2) * blocks
        acc.lut += math.ceil(n / 2) * rom_lut + LOOKUP_LUT_PER_BIT * fi.width * n
        acc.lutram += math.ceil(n / 2) * rom_lut
    # gate mixing: 3H products accum x accum, adds, the gate pipeline
    gate_dsp, gate_lut = mult_cost(a.width, a.width, c.fam)
    acc.multipliers += 3 * h
    acc.dsp += 3 * h * gate_dsp
    acc.lut += 3 * h * gate_lut + GRU_GLUE_LUT_PER_UNIT_BIT * h * a.width
    acc.ff += GRU_GLUE_FF_PER_UNIT_BIT * h * a.width
    acc.notes.append(f"gates: {3 * h} element-wise products {a.width}x{a.width} bit (r*h~, (1-z)*n, z*h)")
    fam = _family_key(c)
    tail = 2 * TABLE_CYCLES[fam] + 3 + 2 * GATE_PRODUCT_CYCLES[fam]
    return _module(ly.name, ly.op, acc, max(cyc_ih, cyc_hh) + tail)


def _module(name: str, op: str, acc: _Acc, cycles: int) -> LayerEstimate:
    est = _finish(name, op, acc, _Path(1.0))
    est.cycles = cycles
    est.lut -= LAYER_CONTROL  # hls4ml modules: MODULE_CONTROL is counted per dense call
    est.ff -= LAYER_CONTROL
    return est


def layer_estimates(c: _Ctx, layers: list[Layer], strategy: str) -> list[LayerEstimate]:
    """hls4ml-layout estimates of the IR's layers (dense and GRU: the ops hls4ml and the IR share)."""
    if strategy not in STRATEGIES:
        raise SpillHlsError(
            f"estimate: hls4ml strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}"
        )
    out = []
    for ly in layers:
        if isinstance(ly, GRU):
            out.append(_gru(c, ly, strategy))
        elif isinstance(ly, Dense):
            out.append(_dense(c, ly, strategy))
        else:
            raise SpillHlsError(
                f"estimate: the hls4ml layout has no kernel for the {ly.op} layer {ly.name!r}"
            )
    return out
