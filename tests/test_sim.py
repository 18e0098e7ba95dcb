"""The spill model: configuration validation, determinism of the draws, kernels, gradients, API."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from spill_hls.sim import SpillBatch, SpillConfig, SpillModel, sdf, summarize
from spill_hls.sim.model import _transit_system, nominal_current, programmed_ramp, transit_chains
from spill_hls.sim.sets import (
    EVALUATION_CAPACITY,
    TRAINING_CAPACITY,
    VALIDATION_CAPACITY,
    evaluation_seeds,
    training_seeds,
    validation_seeds,
)

SHORT = SpillConfig(cycles=40)


@pytest.mark.parametrize(
    "field, value",
    [
        ("substeps", 0),
        ("cycles", 1),
        ("latency", 0),
        ("clip", -1.0),
        ("f_screen", 0.0),
        ("transit_mean", 1e-6),
        ("slow_fraction", 1.5),
        ("ou_tau", 0.0),
        ("meas_noise", -0.1),
        ("q_res", 9.0),
        ("harmonics", (60.0, 1e6)),
        ("transit_shape", 2.0),
        ("dt", float("nan")),
    ],
)
def test_bad_config_names_field_and_range(field, value):
    with pytest.raises(ValueError, match=rf"SpillConfig\.{field}.* must be .*[\[(]"):
        SpillConfig(**{field: value})


def test_config_defaults_are_valid_and_documented():
    cfg = SpillConfig()
    assert cfg.steps == 430 * 5 and abs(cfg.gain - 2.38e-4) < 1e-6
    assert dataclasses.replace(cfg, clip=5.0).clip == 5.0
    src = open(SpillConfig.__module__.replace(".", "/").join(["python/", ".py"])).read()
    for name in SpillConfig.field_names():
        line = next(ln for ln in src.splitlines() if ln.strip().startswith(f"{name}:"))
        assert "#:" in line or name == "spill_factor_hi", name


def test_sets_are_disjoint_nested_and_bounded():
    for n in (1, 10, 1000):
        tr, va, ev = set(training_seeds(n)), set(validation_seeds(n)), set(evaluation_seeds(n))
        assert not (tr & va or tr & ev or va & ev)
    full = [
        set(training_seeds(TRAINING_CAPACITY)),
        set(validation_seeds(VALIDATION_CAPACITY)),
        set(evaluation_seeds(EVALUATION_CAPACITY)),
    ]
    assert sum(map(len, full)) == len(set.union(*full))
    assert training_seeds(100)[:10] == training_seeds(10)
    assert evaluation_seeds() == list(range(1_000_000, 1_001_000))
    for f, cap in (
        (training_seeds, TRAINING_CAPACITY),
        (validation_seeds, VALIDATION_CAPACITY),
        (evaluation_seeds, EVALUATION_CAPACITY),
    ):
        for bad in (0, cap + 1, 2.0):
            with pytest.raises(ValueError, match="set size"):
                f(bad)


def test_same_seed_same_spill_bit_for_bit_whatever_the_batch():
    a = SpillBatch.draw([7], SHORT, dtype=torch.float64)
    b = SpillBatch.draw([3, 99, 7, 12, 5, 8, 1, 2, 4, 6, 11], SHORT, dtype=torch.float64)
    c = SpillBatch.draw(list(range(0, 40)), SHORT, dtype=torch.float64)
    for other, i in ((b, 2), (c, 7)):
        assert torch.equal(a.current[0], other.current[i])
        assert torch.equal(a.meas[0], other.meas[i])
    assert not torch.equal(b.current[0], b.current[1])
    f32 = SpillBatch.draw([7], SHORT)
    assert f32.dtype == torch.float32 and torch.equal(f32.current, a.current.float())


def test_disturbance_statistics_follow_the_config():
    cfg = SpillConfig(cycles=200, ripple_amp=0.0, meas_noise=0.0)
    ou = SpillBatch.draw(range(300), cfg, dtype=torch.float64).current.reshape(300, -1)
    assert abs(float(ou.std()) / cfg.ou_sigma - 1) < 0.05
    lag = round(cfg.ou_tau / cfg.dt_sub)
    corr = float((ou[:, lag:] * ou[:, :-lag]).mean() / ou.var())
    assert abs(corr - np.exp(-1)) < 0.05
    none = SpillBatch.draw([1], SHORT.disturbance_free(), dtype=torch.float64)
    assert float(none.current.abs().max()) == 0 and torch.all(none.meas == 1)


def test_transit_channels_conserve_mass_with_their_means():
    cfg = SpillConfig()
    a, b, h = _transit_system(cfg)
    c, out = b.copy(), []
    for _ in range(20000):
        out.append(h @ c)
        c = a @ c
    out = np.array(out)
    assert abs(out.sum() - 1.0) < 1e-9
    mean_steps = (out * np.arange(1, len(out) + 1)).sum()  # out[0] leaves one sub-step later
    expect = sum(f * k / beta for f, k, beta in transit_chains(cfg))
    assert abs(mean_steps - expect) < 1e-6
    assert abs(expect * cfg.dt_sub - (0.5 * 1e-4 + 0.5 * 2.5e-3)) < 1e-12


def test_ramp_and_disturbance_free_spill_are_flat():
    cfg = SpillConfig()
    nom, ramp = nominal_current(cfg), programmed_ramp(cfg)
    assert 0 <= nom[0] < 1 and 60 < nom[-1] < 70 and np.all(np.diff(nom) > 0)
    assert ramp.max() <= cfg.current_max
    spills = SpillBatch.draw([0], cfg.disturbance_free(), dtype=torch.float64)
    model = SpillModel.for_spills(spills)
    st = model.initial_state(spills)
    e_start = float(st.e)
    s = torch.stack([model.step(st, torch.zeros(1, dtype=torch.float64)) for _ in range(cfg.cycles)], 1)
    assert float(sdf(s)) > 0.99
    assert torch.allclose(s[0, -100:], torch.ones(100, dtype=torch.float64), atol=2e-3)
    # Mass: what left through the monitor plus what is in transit is what the separatrix released.
    released = float(s.sum()) * cfg.r_nom + float(st.comp.sum())
    assert abs(released - (float(st.e) - e_start)) < 1e-9


def _trace(model: SpillModel, spills: SpillBatch, actions: torch.Tensor) -> torch.Tensor:
    st = model.initial_state(spills)
    return torch.stack([model.step(st, actions[:, k]) for k in range(actions.shape[1])], 1)


def test_intensity_gradient_matches_finite_differences():
    cfg = SpillConfig(cycles=30, latency=1)
    spills = SpillBatch.draw([11, 12], cfg, dtype=torch.float64)
    model = SpillModel.for_spills(spills)
    gen = torch.Generator().manual_seed(0)
    actions = 0.5 * torch.randn(2, cfg.cycles, generator=gen, dtype=torch.float64)
    weights = torch.randn(2, cfg.cycles, generator=gen, dtype=torch.float64)
    actions.requires_grad_(True)
    (_trace(model, spills, actions) * weights).sum().backward()
    grad = actions.grad
    assert grad.abs().max() > 0
    eps = 1e-6
    checked = 0
    for b, k in ((0, 0), (0, 5), (1, 10), (1, 17), (0, 24), (1, 28)):
        with torch.no_grad():
            up, down = actions.detach().clone(), actions.detach().clone()
            up[b, k] += eps
            down[b, k] -= eps
            fd = float(
                ((_trace(model, spills, up) - _trace(model, spills, down)) * weights).sum() / (2 * eps)
            )
        assert abs(fd - float(grad[b, k])) <= 1e-5 * max(1.0, abs(fd)), (b, k, fd, grad[b, k])
        checked += abs(fd) > 1e-3
    assert checked >= 3


def test_step_api_latency_clip_and_limits():
    cfg = SpillConfig(cycles=20, latency=3, clip=2.0)
    spills = SpillBatch.draw([1, 2, 3], cfg)
    model = SpillModel.for_spills(spills)
    st = model.initial_state(spills)
    currents = []
    for k in range(cfg.cycles):
        a = torch.full((3,), 50.0 if k == 0 else 0.0)
        s = model.step(st, a)
        assert s.shape == (3,) and torch.all(s >= 0)
        currents.append(st.current - model.ramp[k, -1])
    # The action of cycle 0 shows up in cycle 0 + latency - 1 = 2 (latency counts from the sample
    # that triggered it), clipped to 2 A.
    assert [float(c[0]) for c in currents[:4]] == pytest.approx([0.0, 0.0, 2.0, 0.0], abs=1e-4)
    with pytest.raises(IndexError):
        model.step(st, torch.zeros(3))
    with pytest.raises(ValueError, match="SpillConfig"):
        SpillModel(SpillConfig()).initial_state(spills)


def test_sdf_and_summary():
    s = torch.tensor([[1.0, 1.0, 1.0, 1.0], [0.0, 2.0, 0.0, 2.0]])
    assert torch.allclose(sdf(s), torch.tensor([1.0, 0.5]))
    assert summarize(sdf(s)) == pytest.approx((0.75, 0.25))
    with pytest.raises(ValueError):
        sdf(torch.ones(3))
