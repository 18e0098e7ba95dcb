"""`spill-hls identify`: the posterior over a machine's mismatch parameters from its logged spills.

Two passes of the observer's likelihood (identify/likelihood.py), then one of its estimates:
1. latency x screening x slow share, coarse: the latency's posterior (a delay of the action's
   effect and a slower screening look alike, so they are searched together);
2. at the latency found, screening x slow share x slow time on a finer grid: their posterior
   means and intervals;
3. the observer built for that machine, with a wide mains bank, on the same spills: the ripple
   scale from its harmonic coefficients, the mains offset from its bank's weights, and up to two
   extra lines from the spectrum of what it could not predict.
The observer's likelihood is overconfident (its noise model is simplified), so each posterior is
tempered by `temper` (measured: bench/identify_coverage.py); the intervals of the ripple scale and
the mains offset come from the known spread of their per-spill draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import torch

from spill_hls.controllers.observer import (
    ObserverHypotheses,
    ObserverParams,
    bank_scale,
    line_grid,
    ripple_prior_std,
)
from spill_hls.errors import SpillHlsError
from spill_hls.identify.likelihood import replay
from spill_hls.sim.config import SpillConfig

#: latencies searched, cycles
LATENCIES = (1, 2, 3, 4, 5, 6)
#: factors on the assumed machine's screening cutoff / slow share / slow time
COARSE: dict[str, tuple[float, ...]] = {"f_screen": (0.7, 1.0, 1.4), "slow_fraction": (0.7, 1.0, 1.3)}
FINE: dict[str, tuple[float, ...]] = {
    "f_screen": (0.65, 0.85, 1.1, 1.35),
    "slow_fraction": (0.7, 0.9, 1.1, 1.3),
    "slow_mean": (0.7, 0.9, 1.1, 1.3),
}
#: tempering of the summed log-likelihoods (bench/identify_coverage.py)
TEMPER = 0.05
#: the interval's two-sided coverage
LEVEL = 0.9
_Z = 1.6448536269514722  # the normal quantile of 0.95
#: extra lines searched, Hz, and how much above the spectrum's median a line must stand
LINE_BAND = (20.0, 400.0)
LINE_STEP = 20.0
LINE_GAIN = 3.0


@dataclass
class Estimate:
    """One parameter: its MAP (or posterior mean), an interval, and whether the data identify it."""

    value: float
    lo: float | None = None
    hi: float | None = None
    identified: bool = True
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"value": self.value, "identified": self.identified}
        if self.lo is not None and self.hi is not None:
            out["interval"] = [self.lo, self.hi]
        if self.note:
            out["note"] = self.note
        return out


@dataclass
class Identification:
    """The identified machine and the posterior behind it."""

    machine: SpillConfig
    estimates: dict[str, Estimate]
    latency_posterior: dict[int, float]
    spills: list[int]
    lines: list[tuple[float, float]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "spills": self.spills,
            "level": LEVEL,
            "temper": TEMPER,
            "estimates": {k: v.to_dict() for k, v in self.estimates.items()},
            "latency_posterior": {str(k): round(v, 6) for k, v in self.latency_posterior.items()},
            "extra_lines": [{"freq_hz": f, "amp_a": a} for f, a in self.lines],
            "warnings": self.warnings,
            "seconds": round(self.seconds, 3),
        }


def _weights(total: np.ndarray) -> np.ndarray:
    z = TEMPER * (total - total.max())
    w = np.exp(z)
    return w / w.sum()


def _grid_hypotheses(
    base: SpillConfig, latencies: tuple[int, ...], grid: dict[str, tuple[float, ...]]
) -> Any:
    return ObserverHypotheses(
        latency=tuple(lat - base.latency for lat in latencies),
        f_screen=grid.get("f_screen", (1.0,)),
        slow_fraction=grid.get("slow_fraction", (1.0,)),
        slow_mean=grid.get("slow_mean", (1.0,)),
    )


def _marginal(w: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    mean = float((w * values).sum())
    return mean, float(math.sqrt(max((w * (values - mean) ** 2).sum(), 0.0)))


def _continuous(
    name: str, w: np.ndarray, values: np.ndarray, base_value: float, factors: tuple[float, ...]
) -> Estimate:
    """Posterior mean and interval of one parameter on its grid; unidentified if the posterior
    is no narrower than the grid."""
    mean, sd = _marginal(w, values)
    grid_lo, grid_hi = base_value * min(factors), base_value * max(factors)
    spread = grid_hi - grid_lo
    # the grid's own step bounds the resolution: half a step of sd at least
    step = spread / max(len(factors) - 1, 1)
    sd = math.hypot(sd, 0.5 * step / _Z)
    est = Estimate(mean, mean - _Z * sd, mean + _Z * sd)
    if sd > 0.3 * spread:
        est.identified = False
        est.note = "the spills do not identify it (posterior about as wide as the prior range)"
    return est


def _ripple_scale(obs: Any, base: SpillConfig, k_spills: int, seed: int = 0) -> Estimate:
    """The ripple amplitude's scale on `base`: the harmonic coefficients' power over the ripple
    law's prior power, per harmonic and spill, and its interval from the law's per-spill draws."""
    nh = len(base.harmonics)
    x, p = obs._x.numpy(), obs._p.numpy()
    w = obs._weights().numpy()  # (K, NK)
    sd = ripple_prior_std(base)  # per coefficient, at scale 1
    coef = x[..., : 2 * nh]
    var = np.diagonal(p, axis1=-2, axis2=-1)[..., : 2 * nh]
    power = ((coef**2 + var) * w[..., None]).sum(1)  # (K, 2H): E[c^2 | data]
    ratio = power / np.concatenate([sd, sd]) ** 2  # E = scale^2 under the law
    est2 = float(ratio.mean())
    # the sampling distribution of that mean under the law (spread and spill factor draws)
    rng = np.random.default_rng(seed)
    n = 4000
    spread = rng.random((n, k_spills, nh)) * base.harmonic_spread
    factor = base.spill_factor_lo + (base.spill_factor_hi - base.spill_factor_lo) * rng.random(
        (n, k_spills, 1)
    )
    phase = rng.random((n, k_spills, nh)) * 2 * math.pi
    amp2 = (spread * factor) ** 2
    e_amp2 = (base.harmonic_spread**2 / 3.0) * (
        (base.spill_factor_lo**2 + base.spill_factor_lo * base.spill_factor_hi + base.spill_factor_hi**2)
        / 3.0
    )
    cos2, sin2 = np.cos(phase) ** 2, np.sin(phase) ** 2
    sim = np.concatenate([amp2 * cos2, amp2 * sin2], -1) / (e_amp2 / 2.0)
    q_lo, q_hi = np.quantile(sim.mean((1, 2)), [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
    value = base.ripple_amp * math.sqrt(max(est2, 1e-12))
    lo = base.ripple_amp * math.sqrt(max(est2 / q_hi, 0.0))
    hi = base.ripple_amp * math.sqrt(max(est2 / q_lo, 0.0))
    return Estimate(value, lo, hi)


def _mains(obs: Any, base: SpillConfig, params: ObserverParams, k_spills: int) -> Estimate:
    """The mains offset (Hz): the bank's posterior frequency per spill, averaged; the interval
    from the per-spill jitter and the bank's own spread."""
    w = obs._weights().numpy()  # (K, bank): one machine
    scale = bank_scale(params)
    f_k = base.mains_freq * (1.0 + (w * scale[None, :]).sum(1))
    spread = np.sqrt((w * (base.mains_freq * scale[None, :] - (f_k - base.mains_freq)[:, None]) ** 2).sum(1))
    offset = float(f_k.mean() - base.mains_freq)
    sd = math.sqrt(base.mains_jitter**2 + float((spread**2).mean())) / math.sqrt(k_spills)
    est = Estimate(offset, offset - _Z * sd, offset + _Z * sd)
    edge = base.mains_freq * params.bank_span
    if abs(offset) > 0.9 * edge:
        est.note = f"at the edge of the searched band (+-{edge:.2f} Hz)"
    return est


def _extra_line(
    intensity: np.ndarray,
    action: np.ndarray,
    machine: SpillConfig,
    params: ObserverParams,
    grid: tuple[float, ...] | None = None,
) -> tuple[float, float, float] | None:
    """One ripple line `machine` lacks: the observer's line hypotheses (a fixed observer per
    candidate every LINE_STEP Hz over LINE_BAND, the modelled lines skipped) scored by their
    marginal likelihood summed over the spills against the observer without the line. Returns
    (frequency, amplitude, tempered log-likelihood gain) of the best candidate, or None."""
    grid = grid or line_grid(machine, LINE_BAND[0], LINE_BAND[1], LINE_STEP)
    if not grid:
        return None
    run = replay(intensity, action, machine, params, ObserverHypotheses(line=grid, line_bank=3))
    members = [run.observer, *run.observer._members]
    ll = np.stack(
        [(torch.logsumexp(o._loglik, 1) - math.log(o._loglik.shape[1])).numpy() for o in members], 1
    )
    gain = TEMPER * (ll[:, 1:].sum(0) - ll[:, 0].sum())  # (F,)
    best = int(gain.argmax())
    if gain[best] < LINE_GAIN:
        return None
    member = members[1 + best]
    nh = member._nh
    x, w = member._x.numpy(), member._weights().numpy()  # (K, NK, n), (K, NK)
    amp = np.hypot(x[..., nh - 1], x[..., 2 * nh - 1])  # the line's cos and sin: the last of each
    return float(grid[best]), float((w * amp).sum(1).mean()), float(gain[best])


def identify_machine(
    intensity: np.ndarray,
    action: np.ndarray,
    base: SpillConfig,
    params: ObserverParams,
    *,
    open_loop: bool = False,
    spill_ids: list[int] | None = None,
    max_lines: int = 2,
) -> Identification:
    """The posterior over the mismatch parameters of the machine behind logged spills (K, T)."""
    import time

    from spill_hls.training.common import tune_threads

    tune_threads()  # the replay is small ops per tick: one thread is fastest (training/common.py)
    t0 = time.perf_counter()
    if intensity.ndim != 2 or intensity.shape != action.shape or intensity.shape[1] != base.cycles:
        raise SpillHlsError(f"the logged spills must be (K, {base.cycles}) traces")
    k_spills = intensity.shape[0]
    warnings: list[str] = []
    est: dict[str, Estimate] = {}
    if open_loop or not np.any(action):
        # no action: latency and screening leave no trace in the spills
        warnings.append("open-loop spills: the latency and the screening cutoff are not identifiable")
        latencies: tuple[int, ...] = (base.latency,)
        coarse: dict[str, tuple[float, ...]] = {"slow_fraction": COARSE["slow_fraction"]}
    else:
        latencies, coarse = LATENCIES, COARSE
    first = replay(intensity, action, base, params, _grid_hypotheses(base, latencies, coarse))
    total = first.loglik.sum(0)
    w = _weights(total)
    lat_post = {
        lat: float(sum(wi for wi, m in zip(w, first.machines, strict=True) if m.latency == lat))
        for lat in latencies
    }
    latency = max(lat_post, key=lambda lat: lat_post[lat])
    if len(latencies) > 1:
        est["latency"] = Estimate(float(latency), note=f"posterior {lat_post[latency]:.3f}")
        if lat_post[latency] < 0.9:
            warnings.append(f"latency {latency} has posterior {lat_post[latency]:.2f} only")
    else:
        est["latency"] = Estimate(float(latency), identified=False, note="open loop: not identifiable")
    # 2. the continuous transit / screening parameters at that latency
    at = replace(base, latency=latency)
    fine = dict(FINE) if len(latencies) > 1 else {k: v for k, v in FINE.items() if k != "f_screen"}
    second = replay(intensity, action, at, params, _grid_hypotheses(at, (latency,), fine))
    w2 = _weights(second.loglik.sum(0))
    machine = at
    for name, factors in fine.items():
        values = np.array([getattr(m, name) for m in second.machines])
        e = _continuous(name, w2, values, getattr(at, name), factors)
        est[name] = e
        if not e.identified:
            warnings.append(f"{name}: {e.note}")
        else:
            change: dict[str, Any] = {name: min(e.value, 1.0) if name == "slow_fraction" else e.value}
            machine = replace(machine, **change)
    if "f_screen" not in fine:
        est["f_screen"] = Estimate(base.f_screen, identified=False, note="open loop: not identifiable")
    # 3. ripple, mains and extra lines from the observer built for that machine
    wide = params
    third = replay(intensity, action, machine, wide)
    scale = _ripple_scale(third.observer, machine, k_spills)
    est["ripple_amp"] = scale
    mains = _mains(third.observer, machine, wide, k_spills)
    est["mains_offset"] = mains
    if mains.note:
        warnings.append(f"mains_offset: {mains.note}")
    ratio = (base.mains_freq + mains.value) / base.mains_freq
    machine = replace(
        machine,
        ripple_amp=scale.value,
        mains_freq=base.mains_freq + mains.value,
        harmonics=tuple(f * ratio for f in base.harmonics),
    )
    lines: list[tuple[float, float]] = []
    for _ in range(max_lines):
        line = _extra_line(intensity, action, machine, params)
        if line is None:
            break
        # refine: candidates every LINE_STEP / 8 Hz within a grid step of the best
        near = line_grid(machine, line[0] - LINE_STEP * 0.75, line[0] + LINE_STEP * 0.75, LINE_STEP / 8)
        line = _extra_line(intensity, action, machine, params, near) or line
        lines.append((round(line[0], 3), line[1]))
        machine = replace(
            machine,
            extra_lines=(*machine.extra_lines, round(line[0], 3)),
            extra_amps=(*machine.extra_amps, line[1]),
        )
    return Identification(
        machine,
        est,
        lat_post,
        spill_ids if spill_ids is not None else list(range(k_spills)),
        lines,
        warnings,
        time.perf_counter() - t0,
    )
