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
from hypothesis import given, settings
from hypothesis import strategies as st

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


SEGMENTS = st.lists(
    st.tuples(
        st.sampled_from(["ordinary", "gap", "floor", "ceiling", "burst", "dip"]),
        st.integers(1, 100),  # ticks
        st.floats(0.0, 1.0),  # where in its range a burst or dip lies
    ),
    min_size=1,
    max_size=6,
)


def segmented(cycles: int, segments: list, floor: float, ceiling: float) -> np.ndarray:
    """A steady beam (s = 1) with `segments` (kind, ticks, where) one after another, then at least
    30 ordinary ticks."""
    s, t = np.ones(cycles), 0
    for kind, length, where in segments:
        end = min(t + length, cycles - 30)
        s[t:end] = {
            "ordinary": s[t:end],
            "gap": 0.0,
            "floor": floor,
            "ceiling": 1.0e6,
            "burst": 2.0 + where * (ceiling - 2.0),
            "dip": floor + where * -floor,
        }[kind]
        t = end
    return s


@needs_csim
@settings(max_examples=30, deadline=None)
@given(spills=st.lists(SEGMENTS, min_size=8, max_size=8))
def test_h3_fuzz_gaps_floors_and_bursts(runs: dict[str, Run], spills: list) -> None:
    """builtin:observer on 8 spills of a steady beam (s = 1, as the stress spills) with random gaps,
    floor and ceiling samples, bursts and dips, then 30 ordinary ticks: the emulator equals the
    csim, and the observer acts again in those last ticks (about 2 % of such spills silenced it
    before the fix)."""
    project = runs["observer"].project
    ir = load_ir(project)
    fmt = Precision.parse(ir.input_precision)
    floor, ceiling = fmt.min_value + 1.0, fmt.max_value + 1.0  # the input format's range in s
    s = np.stack([segmented(ir.layers[0].cycles, segments, floor, ceiling) for segments in spills])
    em = Emulator(ir, len(s))
    em.reset()
    raw = np.stack([em.step(s[:, k])[1] for k in range(s.shape[1])], 1)
    acc = compare(raw, run_csim(build_csim(project, build_type=""), s))
    assert acc.bit_exact, acc.summary()
    # a silenced observer gives exactly 0; one that acts may sit on the 80 A rail for some ticks
    acting = [np.count_nonzero(tail) > 25 and len(np.unique(tail)) > 5 for tail in raw[:, -30:]]
    silent = [segments for segments, ok in zip(spills, acting, strict=True) if not ok]
    assert not silent, silent
