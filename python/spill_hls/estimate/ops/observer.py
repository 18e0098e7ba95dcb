"""The estimator's rule for observer (firmware/ops/observer.h, spill_observer.h): float32 multiply-add
lanes for the products, the hypotheses' dependent chains of division, square root, log and exp."""

from __future__ import annotations

import math

from spill_hls.estimate.primitives import Acc, Ctx, CyclePath, LayerEstimate, bram_blocks, finish
from spill_hls.ir.ops.observer import Observer

#: Vitis HLS's single-precision operators, (DSP, FF, LUT, pipeline stages), as its csynth reports
#: list them: fmul "max_dsp" 3 DSP, 143 FF, 321 LUT, 4 stages and fadd "full_dsp" 2 DSP, 205 FF,
#: 390 LUT, 5 stages (the Instance section of a public csynth report of a float polynomial on
#: xc7z020 at 10 ns, the "hwdesign" HLS pipelining demo; their names fmul_32ns_32ns_32_4_max_dsp_1
#: and fadd_32ns_32ns_32_5_full_dsp_1 recur unchanged in public UltraScale+ reports); fdiv and fsqrt
#: "no_dsp" 0 DSP, 16 stages (fdiv_32ns_32ns_32_16_no_dsp_1, fsqrt_32ns_32ns_32_16_no_dsp_1 in public
#: reports; their fabric cost was not found in a public report and is not counted). Not calibrated
#: against a synthesis of the observer itself.
FMUL, FADD = (3, 143, 321, 4), (2, 205, 390, 5)
#: Why the rule has no error band (no public synthesis of the observer to compare with).
UNCALIBRATED = "float32 operators from public csynth reports"
FDIV_STAGES = FSQRT_STAGES = 16
#: The observer's dependent chain per hypothesis and tick, in operator latencies: the separatrix
#: (log: a division and 8 multiply-adds; a division and a square root), the innovation's square
#: root and division, log Phi (a division, 10 multiply-adds, a log and an exp) and the gap's exp
#: (8 multiply-adds), counted one after another: the hypotheses' chains do not overlap.
_LOG = FDIV_STAGES + 8 * (FMUL[3] + FADD[3])
_EXP = 8 * (FMUL[3] + FADD[3])
OBSERVER_CHAIN = _LOG + 2 * FDIV_STAGES + FSQRT_STAGES + FSQRT_STAGES + FDIV_STAGES
OBSERVER_CHAIN += FDIV_STAGES + 10 * (FMUL[3] + FADD[3]) + _LOG + _EXP + _EXP


def estimate(c: Ctx, ly: Observer) -> LayerEstimate:
    acc = Acc()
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
    path = CyclePath(c.usable)
    path.clocked(math.ceil(ly.products() / lanes))  # each lane's share of the products, II = 1
    path.clocked(ly.hypotheses * 2 * OBSERVER_CHAIN)  # the bank's and the nowcast's chains
    acc.notes.append(
        f"float32: {ly.products():,} products a tick on {lanes} multiply-add lane(s) (fmul + fadd, "
        f"{FMUL[0] + FADD[0]} DSPs each) at II = 1, then {ly.hypotheses} hypotheses x 2 chains of "
        f"{OBSERVER_CHAIN} cycles (division, square root, log, exp); fdiv/fsqrt fabric not counted"
    )
    return finish(ly.name, ly.op, acc, path)
