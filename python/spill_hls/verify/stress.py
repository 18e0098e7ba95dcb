"""`verify --stress`: what a real machine feeds the controller beside ordinary spills. The named
stress sequences (a 10 ms gap, a lost beam, no beam, floor, zero and ceiling samples;
sim/gaps.py) through the emulator and the csim, raw word for raw word, with every action finite;
and the closed loop on evaluation spills with one random 1-10 ms gap each, float against fixed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from spill_hls.convert.precision import Precision
from spill_hls.ir import IR
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig
from spill_hls.sim.gaps import STRESS, random_gaps, stress_spills
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.verify.csim import BitAccuracy
from spill_hls.verify.emulator import EmulatedController, Emulator

#: the seed of the random gaps (one per evaluation spill, the same on every run)
GAP_SEED = 31
#: largest mean SDF difference, float minus fixed, on the gap spills (issue 31's acceptance)
GAP_TOLERANCE = 0.02


@dataclass
class StressResult:
    cases: tuple[str, ...]
    finite: dict[str, bool]  #: every action of the stress sequence finite
    bit: BitAccuracy | None  #: the emulator against the csim on the stress sequences
    gap_spills: int
    gap_sdf_float: float
    gap_sdf_fixed: float

    @property
    def gap_loss(self) -> float:
        return self.gap_sdf_float - self.gap_sdf_fixed

    @property
    def failures(self) -> list[str]:
        out = [f"stress {c}: a non-finite action" for c, ok in self.finite.items() if not ok]
        if self.bit is not None and not self.bit.bit_exact:
            out.append(f"stress sequences: {self.bit.summary()}")
        if abs(self.gap_loss) > GAP_TOLERANCE:
            out.append(f"gap spills: mean SDF float - fixed {self.gap_loss:+.4f} beyond +-{GAP_TOLERANCE:g}")
        return out

    def summary(self) -> dict[str, Any]:
        return {
            "cases": list(self.cases),
            "finite": self.finite,
            "bit_exact": None if self.bit is None else self.bit.bit_exact,
            "gap_spills": self.gap_spills,
            "gap_sdf_float_mean": self.gap_sdf_float,
            "gap_sdf_fixed_mean": self.gap_sdf_fixed,
            "gap_sdf_loss_mean": self.gap_loss,
            "passed": not self.failures,
        }

    def lines(self) -> list[str]:
        bit = "not checked against the csim" if self.bit is None else self.bit.summary()
        return [
            f"  stress     {', '.join(self.cases)}: actions finite in "
            f"{sum(self.finite.values())} of {len(self.finite)}; {bit}",
            f"  gap spills {self.gap_spills} with a random 1-10 ms gap: SDF float {self.gap_sdf_float:.4f}, "
            f"fixed {self.gap_sdf_fixed:.4f} (loss {self.gap_loss:+.5f}; tolerance {GAP_TOLERANCE:g})",
        ]


def stress_inputs(ir: IR, cycles: int) -> np.ndarray:
    """The stress sequences for a design: its input format's floor (e_min + 1) and a huge sample."""
    floor = Precision.parse(ir.input_precision).min_value + 1.0
    return stress_spills(cycles, floor, 1.0e6)


def stress_words(ir: IR, cycles: int) -> tuple[np.ndarray, np.ndarray, dict[str, bool]]:
    """The stress sequences, the emulator's raw words on them, and whether every action is finite."""
    inputs = stress_inputs(ir, cycles)
    em = Emulator(ir, len(STRESS))
    em.reset()
    actions, raw = [], []
    for k in range(inputs.shape[1]):
        a, r = em.step(inputs[:, k])
        actions.append(a)
        raw.append(r)
    act = np.stack(actions, 1)
    return inputs, np.stack(raw, 1), {case: bool(np.isfinite(act[i]).all()) for i, case in enumerate(STRESS)}


def gap_loop(
    ir: IR, controller: Any, machine: SpillConfig, spills: int, threads: int = 1
) -> tuple[float, float]:
    """Mean SDF of the float controller and of the emulator on `spills` evaluation spills with one
    random 1-10 ms gap each (the same gaps for both)."""
    batch = SpillBatch.draw(evaluation_seeds(spills), machine)
    mask = torch.as_tensor(random_gaps(spills, machine.cycles, seed=GAP_SEED))
    with torch.no_grad():
        ref = run_loop(controller, batch, observed=mask)
        fix = run_loop(EmulatedController(ir, threads=threads), batch, observed=mask)
    return float(ref.sdf.double().mean()), float(fix.sdf.double().mean())
