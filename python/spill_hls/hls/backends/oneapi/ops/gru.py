"""How the oneAPI backend builds gru (its loops' #pragma unroll factors)."""

from __future__ import annotations

from spill_hls.hls.backends.base import Schedule, Unroll, divisor_at_most
from spill_hls.hls.backends.oneapi.notes import built_note
from spill_hls.ir.ops.gru import GRU


def schedule(ly: GRU) -> Schedule:
    """W_ih x and W_hh h share the loop over the 3H gate rows (kernels.h), each with its own inner
    loop: the rows unroll only as far as both products' multipliers allow."""
    h, n_in = ly.hidden, ly.n_in
    m_ih, m_hh = ly.multipliers_ih(), ly.multipliers_hh()
    u_ih, u_hh = divisor_at_most(n_in, m_ih), divisor_at_most(h, m_hh)
    rows = min(m_ih // n_in if u_ih == n_in else 1, m_hh // h if u_hh == h else 1)
    u_gate = divisor_at_most(3 * h, rows)
    built_ih, built_hh = u_gate * u_ih, u_gate * u_hh
    return Schedule(
        unrolls=(
            Unroll("unroll_gate", u_gate, "gate rows"),
            Unroll("unroll_ih", u_ih, "W_ih x's inputs"),
            Unroll("unroll_hh", u_hh, "W_hh h's inputs"),
        ),
        multipliers=(built_ih, built_hh),
        unbuilt=built_note(ly, "W_ih x", ly.reuse_factor, ly.products_ih(), m_ih, built_ih)
        + built_note(ly, "W_hh h", ly.reuse_hh, ly.products_hh(), m_hh, built_hh),
    )
