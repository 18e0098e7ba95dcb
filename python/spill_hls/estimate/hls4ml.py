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
from spill_hls.estimate.primitives import (
    DISTRIBUTED_MAX_BITS,
    LAYER_CONTROL,
    Acc,
    Ctx,
    CyclePath,
    LayerEstimate,
    bram_blocks,
    finish,
    mult_cost,
    rom_cost,
    t_add,
)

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
#: Control of one module (FSM, loop counters): LUT and FF each.
MODULE_CONTROL = 100
#: Registers per DSP product of a reuse-factor-1 Resource dense (partial sums at the cycle cut):
#: 5.3-10 in the seven published modules (D3, D4, D5, G2's and G4's two); their median.
RF1_RESOURCE_FF_PER_DSP = 6.6
#: A reuse-factor-1 Resource dense is scheduled in one state (all seven published modules: 1 cycle).
RF1_RESOURCE_CYCLES = 1
#: Latency strategy: the products are registered, then the adder tree takes one cycle per this many
#: levels (G3's 6- and 20-input modules: 2 and 3 cycles; D11 and G3's 64-input head: 3).
LATENCY_TREE_LEVELS_PER_CYCLE = 4


@dataclass(frozen=True)
class Matvec:
    """One hls4ml dense call: sizes, reuse factor, operand and accumulator widths, raw weights."""

    label: str
    n_in: int
    n_out: int
    rf: int
    w_w: int
    w_x: int
    w_acc: int
    raw: list[int] | None


def dense_module(c: Ctx, acc: Acc, mv: Matvec, strategy: str) -> int:
    """One hls4ml dense call (nnet::dense_resource / dense_latency) into `acc`; returns its cycles."""
    if mv.rf == 1:
        return dense_constant(c, acc, mv, strategy)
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
    path = CyclePath(c.usable)
    path.clocked(1)  # the first weight word
    c.mult(path, w_w, w_x)
    path.clocked(rf - 1)
    path.comb(t_add(w_acc))
    return path.total()


def dense_constant(c: Ctx, acc: Acc, mv: Matvec, strategy: str) -> int:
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


def module(name: str, op: str, acc: Acc, cycles: int) -> LayerEstimate:
    est = finish(name, op, acc, CyclePath(1.0))
    est.cycles = cycles
    est.lut -= LAYER_CONTROL  # hls4ml modules: MODULE_CONTROL is counted per dense call
    est.ff -= LAYER_CONTROL
    return est


def check_strategy(strategy: str) -> None:
    """Refuse a strategy hls4ml does not have."""
    if strategy not in STRATEGIES:
        raise SpillHlsError(
            f"estimate: hls4ml strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}"
        )
