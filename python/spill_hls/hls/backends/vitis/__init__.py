"""The Vitis HLS backend: ap_fixed types, a CMake csim and a Vitis HLS script.

Its schedule is the function's `PIPELINE II = reuse factor` with its weight arrays partitioned by
the multipliers and `ALLOCATION` capping them (kernels.h's SPILL_PRAGMA lines); the pipeline
unrolls every loop in it, so its loops' SPILL_UNROLL factors are their trip counts. The float
observer is not pipelined: its row loops unroll by its lanes and ALLOCATION caps its float
multipliers and adders at that many.
"""

from __future__ import annotations

from spill_hls.hls.backends.base import Backend, Schedule, Unroll
from spill_hls.hls.backends.common import COMMON_FILES, lanes_unroll
from spill_hls.ir.ops import GRU, Conv1DStream, Dense, Op
from spill_hls.ir.ops.observer import Observer


def _dense(ly: Dense) -> Schedule:
    n_out, n_in = ly.n_out, ly.n_in
    return Schedule(
        unrolls=(Unroll("unroll_out", n_out, "outputs"), Unroll("unroll_in", n_in, "inputs")),
        multipliers=(ly.multipliers(),),
    )


def _conv1d_stream(ly: Conv1DStream) -> Schedule:
    c_out, c_in, k = ly.c_out, ly.c_in, ly.kernel_size
    return Schedule(
        unrolls=(
            Unroll("unroll_out", c_out, "output channels"),
            Unroll("unroll_in", c_in, "input channels"),
            Unroll("unroll_tap", k, "taps"),
        ),
        multipliers=(ly.multipliers(),),
    )


def _gru(ly: GRU) -> Schedule:
    h, n_in = ly.hidden, ly.n_in
    return Schedule(
        unrolls=(
            Unroll("unroll_gate", 3 * h, "gate rows"),
            Unroll("unroll_ih", n_in, "W_ih x's inputs"),
            Unroll("unroll_hh", h, "W_hh h's inputs"),
        ),
        multipliers=(ly.multipliers_ih(), ly.multipliers_hh()),
    )


def _observer(ly: Observer) -> Schedule:
    lanes = ly.multipliers()
    return Schedule(unrolls=(lanes_unroll(lanes),), multipliers=(lanes,))


def _no_loops(ly: Op) -> Schedule:
    """pid, clip: the function's PIPELINE II is the whole schedule."""
    return Schedule()


VITIS = Backend(
    name="vitis",
    files=(
        ("spill_types.h.j2", "firmware/spill_types.h"),
        *COMMON_FILES,
        ("CMakeLists.txt.j2", "CMakeLists.txt"),
        ("build_prj.tcl.j2", "build_prj.tcl"),
        ("README.md.j2", "README.md"),
    ),
    copied=(("spill_pragmas.h", "firmware/spill_pragmas.h"),),
    includes=("fixed", "ap_types"),
    schedules={
        "dense": _dense,
        "conv1d_stream": _conv1d_stream,
        "gru": _gru,
        "observer": _observer,
        "pid": _no_loops,
        "clip": _no_loops,
    },
    unroll_spelling="HLS UNROLL factor = {n}",
)
