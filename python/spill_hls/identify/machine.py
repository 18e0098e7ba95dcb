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

from spill_hls.controllers.observer import (
    ObserverHypotheses,
    ObserverParams,
    bank_scale,
    line_grid,
    ripple_prior_std,
)
from spill_hls.errors import SpillHlsError
from spill_hls.identify.likelihood import replay, replay_lines
from spill_hls.sim.config import SpillConfig

#: latencies searched, cycles
LATENCIES = (1, 2, 3, 4, 5, 6)
#: factors on the assumed machine's screening cutoff / slow share / slow time
#: the screening cutoff is searched as a nuisance "effective lag": the observer's likelihood puts
#: the actuator's lag well below the true cutoff (at the nominal machine its maximum is near
#: 0.3-0.7 x the cutoff; bench/results/adaptation.md), so the cutoff is reported as not identified
#: and kept, while searching it down to 0.3 keeps that bias from moving the latency by a cycle
COARSE: dict[str, tuple[float, ...]] = {"f_screen": (0.2, 0.3, 0.4, 0.55, 0.75, 1.0, 1.4, 2.0)}
FINE: dict[str, tuple[float, ...]] = {
    "f_screen": (0.3, 0.45, 0.65, 0.9),
    "slow_fraction": (0.7, 0.85, 1.0, 1.15, 1.3),
    "slow_mean": (0.7, 1.0, 1.3),
}
#: mains hypotheses of the machine scans (passes 1 and 2)
SCAN_BANK = 3
#: tempering of the summed log-likelihoods (bench/identify_coverage.py)
TEMPER = 0.05
#: the interval's two-sided coverage
LEVEL = 0.9
_Z = 1.6448536269514722  # the normal quantile of 0.95
#: extra lines searched, Hz, and how much above the spectrum's median a line must stand
LINE_BAND = (20.0, 400.0)
LINE_STEP = 5.0
LINE_GAIN = 3.0
#: the prior std of an extra line's cos and sin coefficients, A, and the largest amplitude taken
#: for a line (the adaptation prior's lines are 0.1-0.6 A)
LINE_PRIOR_A, LINE_MAX_A = 0.4, 1.2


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
    nh, nl = len(base.harmonics), len(base.lines)  # state: [cos (lines), sin (lines), bias, E_0]
    x, p = obs._x.numpy(), obs._p.numpy()
    w = obs._weights().numpy()  # (K, NK)
    sd = ripple_prior_std(base)  # per coefficient, at scale 1
    pick = np.r_[0:nh, nl : nl + nh]  # the harmonics' cos and sin
    coef = x[..., pick]
    var = np.diagonal(p, axis1=-2, axis2=-1)[..., pick]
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
    intensity: np.ndarray, action: np.ndarray, machine: SpillConfig, params: ObserverParams
) -> tuple[float, float, float] | None:
    """One ripple line `machine` lacks: every LINE_STEP Hz over LINE_BAND (the modelled lines
    skipped) a hypothesis of the observer's bank (identify/likelihood.py `replay_lines`), scored
    by its marginal likelihood summed over the spills against no line. Returns (frequency,
    amplitude, tempered log-likelihood gain) of the best candidate, or None."""
    grid = line_grid(machine, LINE_BAND[0], LINE_BAND[1], LINE_STEP)
    if not grid:
        return None
    ll, amp = replay_lines(intensity, action, machine, params.replace(bank=SCAN_BANK), grid, LINE_PRIOR_A)
    gain = TEMPER * (ll[:, 1:].sum(0) - ll[:, 0].sum())  # (F,)
    # a "line" far above the prior's amplitudes is the model's misfit (a slow wander, a
    # closed-loop resonance), not a ripple line
    gain = np.where(amp.mean(0) <= LINE_MAX_A, gain, -np.inf)
    best = int(gain.argmax())
    if gain[best] < LINE_GAIN:
        return None
    return float(grid[best]), float(amp[:, best].mean()), float(gain[best])


def _with_mains(cfg: SpillConfig, base: SpillConfig, offset: float) -> SpillConfig:
    """`cfg` with the mains (and every harmonic with it) at base's nominal + offset Hz."""
    ratio = (base.mains_freq + offset) / base.mains_freq
    return replace(
        cfg, mains_freq=base.mains_freq + offset, harmonics=tuple(f * ratio for f in base.harmonics)
    )


def identify_machine(
    intensity: np.ndarray,
    action: np.ndarray,
    base: SpillConfig,
    params: ObserverParams,
    *,
    open_loop: bool = False,
    spill_ids: list[int] | None = None,
    max_lines: int = 2,
    rounds: int = 2,
) -> Identification:
    """The posterior over the mismatch parameters of the machine behind logged spills (K, T).

    Block coordinate ascent on the observer's likelihood, `rounds` times: the latency (with the
    screening's effective lag as a nuisance), the extra lines (first round), the slow channel,
    then the mains offset and the ripple scale from the observer built for the machine so far.
    A slow-channel or mains mismatch biases the latency scan by a cycle, so the second round
    scans again around the first round's latency on the corrected machine.
    """
    import time

    from spill_hls.training.common import tune_threads

    tune_threads()  # the replay is small ops per tick: one thread is fastest (training/common.py)
    t0 = time.perf_counter()
    if intensity.ndim != 2 or intensity.shape != action.shape or intensity.shape[1] != base.cycles:
        raise SpillHlsError(f"the logged spills must be (K, {base.cycles}) traces")
    k_spills = intensity.shape[0]
    warnings: list[str] = []
    est: dict[str, Estimate] = {}
    closed = not (open_loop or not np.any(action))
    if not closed:  # no action: latency and screening leave no trace in the spills
        warnings.append("open-loop spills: the latency and the screening cutoff are not identifiable")
    scan = params.replace(bank=SCAN_BANK)  # the machine scans: a smaller mains bank (3x faster)
    machine, lines = base, list[tuple[float, float]]()
    latency, lat_post = base.latency, {base.latency: 1.0}
    offset = 0.0
    for _ in range(rounds):
        if closed:  # 1. the latency, the screening's lag a nuisance
            latencies = LATENCIES
            first = replay(intensity, action, machine, scan, _grid_hypotheses(machine, latencies, COARSE))
            w = _weights(first.loglik.sum(0))
            lat_post = {
                lat: float(sum(wi for wi, m in zip(w, first.machines, strict=True) if m.latency == lat))
                for lat in latencies
            }
            latency = max(lat_post, key=lambda lat: lat_post[lat])
            machine = replace(machine, latency=latency)
        # 2. the extra lines, at that latency: searched anew each round (the first round's latency
        # and slow channel may be off, and a line then stands in for the misfit)
        machine = replace(machine, extra_lines=base.extra_lines, extra_amps=base.extra_amps)
        lines = []
        for _ in range(max_lines):
            line = _extra_line(intensity, action, machine, params)
            if line is None:
                break
            lines.append((round(line[0], 3), line[1]))
            machine = replace(
                machine,
                extra_lines=(*machine.extra_lines, round(line[0], 3)),
                extra_amps=(*machine.extra_amps, line[1]),
            )
        # 3. the slow channel (the screening's lag a nuisance once more)
        fine = dict(FINE) if closed else {k: v for k, v in FINE.items() if k != "f_screen"}
        at = replace(machine, slow_fraction=base.slow_fraction, slow_mean=base.slow_mean)
        second = replay(intensity, action, at, scan, _grid_hypotheses(at, (latency,), fine))
        w2 = _weights(second.loglik.sum(0))
        for name, factors in fine.items():
            values = np.array([getattr(m, name) for m in second.machines])
            e = _continuous(name, w2, values, getattr(at, name), factors)
            if name == "f_screen":  # the effective lag's posterior, not the cutoff's (see COARSE)
                lag = f"effective-lag cutoff {e.value:.4g} Hz [{e.lo:.4g}, {e.hi:.4g}]"
                est[name] = Estimate(base.f_screen, identified=False, note=f"kept; {lag}")
                continue
            est[name] = e
            if e.identified:
                change: dict[str, Any] = {name: min(e.value, 1.0) if name == "slow_fraction" else e.value}
                machine = replace(machine, **change)
        # 4. the mains offset and the ripple scale, from the observer built for that machine
        third = replay(intensity, action, machine, params)
        mains = _mains(third.observer, machine, params, k_spills)
        centre, offset = offset, offset + mains.value
        half = 0.5 * ((mains.hi or 0.0) - (mains.lo or 0.0))
        note = mains.note and f"{mains.note} around {centre:+.2f} Hz: the offset may be larger"
        mains = Estimate(offset, offset - half, offset + half, note=note)
        scale = _ripple_scale(third.observer, machine, k_spills)  # absolute: not relative to machine's
        machine = replace(_with_mains(machine, base, offset), ripple_amp=scale.value)
    est["mains_offset"] = mains
    est["ripple_amp"] = scale
    if closed:
        est["latency"] = Estimate(float(latency), note=f"posterior {lat_post[latency]:.3f}")
        if lat_post[latency] < 0.9:
            warnings.append(f"latency {latency} has posterior {lat_post[latency]:.2f} only")
        warnings.append(
            "f_screen: not identified by this likelihood (biased low); the assumed cutoff is kept"
        )
    else:
        est["latency"] = Estimate(float(base.latency), identified=False, note="open loop: not identifiable")
        est["f_screen"] = Estimate(base.f_screen, identified=False, note="open loop: not identifiable")
    for name in ("slow_fraction", "slow_mean"):
        if not est[name].identified:
            warnings.append(f"{name}: {est[name].note}")
    if mains.note:
        warnings.append(f"mains_offset: {mains.note}")
    for f, a in lines:  # a line at its bound stands in for what the model's structure lacks
        if a > 0.9 * LINE_MAX_A:
            warnings.append(
                f"extra line {f:g} Hz at {a:.2f} A, near the {LINE_MAX_A:g} A bound: the model may "
                "not describe these spills (check them with compare-reference --plant)"
            )
    order = ("latency", "f_screen", "slow_fraction", "slow_mean", "ripple_amp", "mains_offset")
    return Identification(
        machine,
        {k: est[k] for k in order},
        lat_post,
        spill_ids if spill_ids is not None else list(range(k_spills)),
        lines,
        warnings,
        time.perf_counter() - t0,
    )
