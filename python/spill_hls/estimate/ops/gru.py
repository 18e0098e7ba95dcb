"""The estimator's rules for gru: spill-hls's kernel (firmware/ops/gru.h: both matrix-vector
products side by side, the table lookups and the gate mixing) and hls4ml's `gru_static`."""

from __future__ import annotations

import math

from spill_hls.estimate.hls4ml import Matvec, dense_module, module
from spill_hls.estimate.primitives import (
    Acc,
    Ctx,
    CyclePath,
    LayerEstimate,
    add_width,
    finish,
    lookups,
    matvec,
    mult_cost,
    rom_cost,
    t_add,
)
from spill_hls.ir import IR
from spill_hls.ir.ops.gru import GRU
from spill_hls.ir.precision import Precision

#: LUTs per input bit of one table lookup (index arithmetic, clamp): 127-160 per lookup in the
#: sigmoid and tanh module reports of G1, G2, G5-G8 (16-20-bit inputs).
LOOKUP_LUT_PER_BIT = 8
#: The GRU cell's own gate logic beyond its dense and table modules, per hidden unit and accumulator
#: bit: LUT (adds, 1 - z) and registers (the gate pipeline). Read as the cell's report minus its
#: modules' in G1, G2, G5, G6 and G8 (LUT 5.1-7.8, FF 11.6-13.6 per unit and bit).
GRU_GLUE_LUT_PER_UNIT_BIT = 5
GRU_GLUE_FF_PER_UNIT_BIT = 12
#: Cycles of a table lookup and of a gate product by family, as the module reports give them
#: (sigmoid/tanh instances: 1 cycle on UltraScale+, 2 on Virtex-7; the gate mixing around them,
#: three adds and two products: 4-6 cycles on UltraScale+ in G1, G2, G4-G8, 9 on Virtex-7 in G3, G9).
TABLE_CYCLES = {"UltraScale+": 1, "7-series": 2}
GATE_PRODUCT_CYCLES = {"UltraScale+": 1, "7-series": 3}


def gru_widths(ir: IR, ly: GRU) -> tuple[Precision, Precision, Precision, Precision]:
    """A GRU's input, state, weight and accumulator precisions."""
    return ir.tensor(ly.inputs[0]).precision, ir.tensor(ly.output).precision, ly.w_ih.precision, ly.accum


def estimate(c: Ctx, ly: GRU) -> LayerEstimate:
    acc = Acc()
    h = ly.hidden
    x, st, w, a = gru_widths(c.ir, ly)
    act = ly.activation
    tab = ly.table
    m_ih, m_hh = c.backend.schedule(ly).multipliers
    # the two matrix-vector products run side by side (independent)
    cyc_ih = matvec(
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
    cyc_hh = matvec(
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
    path = CyclePath(c.usable)
    path.cycles = max(cyc_ih, cyc_hh)
    # r, z: pre-activation adds (2H), sigmoid lookups (2H)
    acc.lut += 2 * h * add_width(a, a)
    acc.ff += 3 * h * act.width
    path.comb(t_add(a.width))
    sig, tanh = c.ir.table(ly.sigmoid), c.ir.table(ly.tanh)
    lookups(c, acc, sig, 2 * h, path)
    # n = tanh(ax_n + r * ah_n): H products table x accum, H adds, H tanh lookups
    acc.multipliers_of(h, tab.width, a.width, c.fam)
    acc.lut += h * a.width
    c.mult(path, tab.width, a.width)
    path.comb(t_add(a.width))
    lookups(c, acc, tanh, h, path)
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
    return finish(ly.name, ly.op, acc, path)


def family_key(c: Ctx) -> str:
    return c.fam.name if c.fam.name in TABLE_CYCLES else "UltraScale+"


def hls4ml(c: Ctx, ly: GRU, strategy: str) -> LayerEstimate:
    acc = Acc()
    h = ly.hidden
    x, st, w, a = gru_widths(c.ir, ly)
    cyc_ih = dense_module(
        c,
        acc,
        Matvec("W_ih x", ly.n_in, 3 * h, ly.reuse_factor, w.width, x.width, a.width, ly.w_ih.raw),
        strategy,
    )
    cyc_hh = dense_module(
        c, acc, Matvec("W_hh h", h, 3 * h, ly.reuse_hh, w.width, st.width, a.width, ly.w_hh.raw), strategy
    )
    # tables: sigmoid over 2H, tanh over H, a dual-port copy per two lookups
    for tn, n in ((ly.sigmoid, 2 * h), (ly.tanh, h)):
        t = c.ir.table(tn)
        vf = t.values.precision
        fi = t.input_precision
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
    fam = family_key(c)
    tail = 2 * TABLE_CYCLES[fam] + 3 + 2 * GATE_PRODUCT_CYCLES[fam]
    return module(ly.name, ly.op, acc, max(cyc_ih, cyc_hh) + tail)
