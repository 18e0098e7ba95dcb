"""The FPGA observer through what a machine does (review H3): beam gaps, a lost beam, no beam, a
floor, a zero and a ceiling sample (spill_hls.sim.gaps.stress_spills), for builtin:observer and
builtin:observer-gru16. The emulator equals the csim bit for bit on them, and the observer goes on
acting after the beam returns, as the float observer does (before the fix its float32 state turned
NaN and it gave 0 A for the rest of the spill).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from spill_hls.artifact import load_model
from spill_hls.convert.api import convert
from spill_hls.hls.vectors import float_actions
from spill_hls.ir import load_ir
from spill_hls.ir.precision import Precision
from spill_hls.sim.gaps import RETURNS, STRESS, stress_spills
from spill_hls.verify.csim import build_csim, compare, run_csim
from spill_hls.verify.emulator import Emulator

MODELS = ("observer", "observer-gru16")
needs_csim = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None, reason="cmake and g++ build the csim"
)


def stress_inputs(project: Path) -> np.ndarray:
    """The stress spills for a project: its input format's floor (s = e_min + 1) and a huge sample."""
    ir = load_ir(project)
    floor = Precision.parse(ir.input_precision).min_value + 1.0
    return stress_spills(ir.layers[0].cycles, floor=floor, ceiling=1.0e6)


class Run:
    """One project's emulator on the stress spills: raw action words, actions and the observer's
    output (its first layer's tensor) at every tick, (spills, ticks) each."""

    def __init__(self, project: Path) -> None:
        self.project, self.inputs = project, stress_inputs(project)
        ir = load_ir(project)
        em = Emulator(ir, len(STRESS))
        em.reset()
        out_format = Precision.parse(ir.tensor(ir.layers[0].output).precision)
        actions, raw, observer = [], [], []
        for k in range(self.inputs.shape[1]):
            a, r = em.step(self.inputs[:, k])
            actions.append(a)
            raw.append(r)
            observer.append(em.tensor(ir.layers[0].output)[:, 0] * out_format.lsb)
        self.action, self.raw, self.observer = (np.stack(v, 1) for v in (actions, raw, observer))


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Run]:
    root = tmp_path_factory.mktemp("observer_gaps")
    out = {}
    for name in MODELS:
        convert(f"builtin:{name}", root / name)
        out[name] = Run(root / name)
    return out


@needs_csim
@pytest.mark.parametrize("name", MODELS)
def test_h3_emulator_equals_csim_on_gaps_and_glitches(runs: dict[str, Run], name: str) -> None:
    run = runs[name]
    csim = run_csim(build_csim(run.project, build_type=""), run.inputs)
    acc = compare(run.raw, csim)
    assert acc.bit_exact, acc.summary()


@pytest.mark.parametrize("name", MODELS)
def test_h3_the_observer_acts_after_the_beam_returns(runs: dict[str, Run], name: str) -> None:
    """After each stress (from the tick the beam returns, or the last 100 ticks where it never
    does) the observer's output varies from tick to tick as on an ordinary spill, never stuck at 0."""
    run, stuck = runs[name], []
    for i, case in enumerate(STRESS):
        back = RETURNS[case]
        after = run.observer[i, run.inputs.shape[1] - 100 if back is None else back :]
        zeros = np.max(np.diff(np.flatnonzero(np.r_[True, after != 0, True]))) - 1  # longest run of 0
        if not (np.isfinite(run.action[i]).all() and zeros < 5 and len(np.unique(after)) > 0.8 * len(after)):
            stuck.append(f"{case}: {zeros} ticks of 0 in a row")
    assert not stuck, stuck


def test_h3_the_fpga_observer_follows_the_float_one_through_the_stress(runs: dict[str, Run]) -> None:
    """builtin:observer's action against the torch observer's on the samples the emulator read (the
    input format's saturation included): within 10 % of the float action's rms on every spill."""
    run = runs["observer"]
    fmt = Precision.parse(load_ir(run.project).input_precision)
    read = np.asarray(fmt.raw_to_float(fmt.quantize_raw(run.inputs.reshape(-1) - 1.0))) + 1.0
    ref = float_actions(load_model("builtin:observer"), read.reshape(run.inputs.shape))
    err = np.sqrt(np.mean((run.action - ref) ** 2, 1))
    far = [
        f"{case}: rms error {e:.2f} A"
        for case, e, r in zip(STRESS, err, ref, strict=True)
        if not e < 0.1 * np.sqrt(np.mean(r**2))
    ]
    assert not far, far
