"""The Intel oneAPI backend: ac_fixed types, a SYCL kernel and the Intel CMake targets.

Intel's compiler has no function pipeline to share multipliers over, so its schedule is the loop
nest's: each product loop unrolls by `#pragma unroll n` (SPILL_UNROLL), the innermost first, as
far as the op's multipliers (products / reuse factor) allow, and the rolled rest of the nest is
the cycles each multiplier is reused over (hls4ml's oneAPI dense kernels unroll and roll their
products the same way). The factors divide the loops' trip counts, so every multiplier is busy
in every iteration; where that builds fewer multipliers than the reuse factor asks, the estimate
costs the ones built and says so. A reuse factor of an op without product loops (pid, clip) is
not built, and the estimate says that too.
"""

from __future__ import annotations

from spill_hls.hls.backends.base import Backend, Schedule, Unroll, divisor_at_most, nest_unrolls
from spill_hls.hls.backends.common import COMMON_FILES, lanes_unroll
from spill_hls.ir.ops import GRU, Conv1DStream, Dense, Op
from spill_hls.ir.ops.observer import Observer


def _built(ly: Op, label: str, reuse: int, products: int, asked: int, built: int) -> tuple[str, ...]:
    """The note for a product whose loops build fewer multipliers than its reuse factor asks."""
    if built == asked:
        return ()
    return (
        f"{ly.name} ({label}): reuse factor {reuse} asks {asked} multipliers; oneAPI unrolls its "
        f"loops by divisors of their trip counts: {built} multiplier{'s' if built > 1 else ''} over "
        f"{products // built} cycles",
    )


def _dense(ly: Dense) -> Schedule:
    m = ly.multipliers()
    u_out, u_in = nest_unrolls((ly.n_out, ly.n_in), m)
    return Schedule(
        unrolls=(Unroll("unroll_out", u_out, "outputs"), Unroll("unroll_in", u_in, "inputs")),
        multipliers=(u_out * u_in,),
        unbuilt=_built(ly, "W x", ly.reuse_factor, ly.products(), m, u_out * u_in),
    )


def _conv1d_stream(ly: Conv1DStream) -> Schedule:
    m = ly.multipliers()
    u_out, u_in, u_tap = nest_unrolls((ly.c_out, ly.c_in, ly.kernel_size), m)
    built = u_out * u_in * u_tap
    return Schedule(
        unrolls=(
            Unroll("unroll_out", u_out, "output channels"),
            Unroll("unroll_in", u_in, "input channels"),
            Unroll("unroll_tap", u_tap, "taps"),
        ),
        multipliers=(built,),
        unbuilt=_built(ly, "W x", ly.reuse_factor, ly.products(), m, built),
    )


def _gru(ly: GRU) -> Schedule:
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
        unbuilt=_built(ly, "W_ih x", ly.reuse_factor, ly.products_ih(), m_ih, built_ih)
        + _built(ly, "W_hh h", ly.reuse_hh, ly.products_hh(), m_hh, built_hh),
    )


def _observer(ly: Observer) -> Schedule:
    lanes = ly.multipliers()
    return Schedule(
        unrolls=(lanes_unroll(lanes),),
        multipliers=(lanes,),
        unbuilt=(
            f"{ly.name}: oneAPI builds the {lanes} lanes as the unroll factor of each row loop, and "
            "gives every other float operation its own operator (no ALLOCATION to share them): "
            "the lanes' DSPs are a floor, not the kernel's",
        ),
    )


def _no_loops(ly: Op) -> Schedule:
    """pid, clip: no product loop to roll; the reuse factor (a Vitis pipeline interval) is not built."""
    if ly.reuse_factor == 1:
        return Schedule()
    return Schedule(
        unbuilt=(
            f"{ly.name}: reuse factor {ly.reuse_factor} not built: oneAPI has no loop in a {ly.op} "
            "to pipeline (it runs once a tick, at its own latency)",
        )
    )


ONEAPI = Backend(
    name="oneapi",
    files=(
        ("spill_types.h.j2", "firmware/spill_types.h"),
        *COMMON_FILES,
        ("kernel.h.j2", "src/kernel.h"),
        ("CMakeLists.txt.j2", "CMakeLists.txt"),
        ("README.md.j2", "README.md"),
    ),
    copied=(("spill_pragmas.h", "firmware/spill_pragmas.h"),),
    includes=("fixed", "ac_types"),
    schedules={
        "dense": _dense,
        "conv1d_stream": _conv1d_stream,
        "gru": _gru,
        "observer": _observer,
        "pid": _no_loops,
        "clip": _no_loops,
    },
    unroll_spelling="#pragma unroll {n}",
)
