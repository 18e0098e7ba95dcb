"""The closed loop and its baselines: shapes, causality, the oracle's advantage, gradients."""

from __future__ import annotations

import pytest
import torch

from spill_hls.controllers import PIDController
from spill_hls.controllers.baselines import OpenLoop, Oracle, Replay, oracle_actions
from spill_hls.loop import LoopResult, run_loop
from spill_hls.sim import SpillBatch, SpillConfig, SpillModel, sdf
from spill_hls.sim.gaps import random_gaps

CFG = SpillConfig(cycles=120)


class Recorder:
    """Constant action; records what it was shown."""

    def __init__(self, value: float) -> None:
        self.value, self.seen = value, []

    def reset(self, spills):
        self.n = spills.size

    def step(self, s):
        self.seen.append(s.clone())
        return torch.full((self.n,), self.value)


def test_run_loop_shapes_and_traces():
    spills = SpillBatch.draw(range(4), CFG)
    with torch.no_grad():
        res = run_loop(Recorder(1.5), spills)
    assert isinstance(res, LoopResult)
    for t in (res.intensity, res.action, res.current):
        assert t.shape == (4, CFG.cycles)
    assert torch.all(res.action == 1.5)
    assert torch.allclose(res.sdf, sdf(res.intensity))
    model = SpillModel.for_spills(spills)
    # Latency 2: the action given after reading cycle 0 is applied from cycle 2 on.
    assert torch.allclose(res.current[:, :2], model.ramp[:2, -1].expand(4, -1))
    assert torch.allclose(res.current[:, 2:], (model.ramp[2:, -1] + 1.5).expand(4, -1), atol=1e-4)


def test_controller_sees_the_same_samples_the_loop_returns():
    spills = SpillBatch.draw(range(3), CFG)
    rec = Recorder(0.0)
    with torch.no_grad():
        res = run_loop(rec, spills)
        ol = run_loop(OpenLoop(), spills)
    assert torch.equal(torch.stack(rec.seen, 1), res.intensity)
    assert torch.equal(ol.intensity, res.intensity)


def test_oracle_beats_open_loop_and_respects_clip():
    spills = SpillBatch.draw(range(20), CFG, dtype=torch.float64)
    with torch.no_grad():
        ol = run_loop(OpenLoop(), spills)
        orc = run_loop(Oracle(), spills)
        clipped = run_loop(Oracle(clip=0.5), spills)
    assert float(orc.sdf.mean()) > 0.9 and torch.all(orc.sdf > ol.sdf)
    assert float(clipped.action.abs().max()) <= 0.5
    acts = oracle_actions(spills)
    assert torch.all(acts[:, -CFG.latency :] == 0)
    with torch.no_grad():  # the oracle is a replay of its actions
        replayed = run_loop(Replay(acts), spills)
    assert torch.equal(replayed.action, acts) and torch.equal(replayed.intensity, orc.intensity)


def test_loop_is_differentiable_through_a_pid():
    spills = SpillBatch.draw(range(3), SpillConfig(cycles=60), dtype=torch.float64)
    pid = PIDController(1.0, 0.2, 0.5).double()
    res = run_loop(pid, spills)
    (1 - res.sdf).mean().backward()
    grads = [p.grad for p in (pid.gp, pid.gi, pid.gd)]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert any(float(g.abs().sum()) > 0 for g in grads)


def test_an_observation_mask_hides_the_beam_from_the_controller_only():
    """A beam gap (H3's loop): the controller reads 0 where the mask is 0, the model goes on."""
    spills = SpillBatch.draw(range(3), CFG)
    mask = torch.as_tensor(random_gaps(3, CFG.cycles, seed=0, shortest=10, longest=20))
    rec = Recorder(0.0)
    with torch.no_grad():
        res = run_loop(rec, spills, observed=mask)
        ol = run_loop(OpenLoop(), spills)
    assert torch.equal(torch.stack(rec.seen, 1), res.intensity)
    gap = mask == 0
    assert 30 <= int(gap.sum()) <= 60 and bool(torch.all(gap.sum(1) >= 10))
    assert torch.all(res.intensity[gap] == 0) and torch.equal(res.intensity[~gap], ol.intensity[~gap])
    with pytest.raises(ValueError, match="observed must be"):
        run_loop(rec, spills, observed=mask[:, :10])
