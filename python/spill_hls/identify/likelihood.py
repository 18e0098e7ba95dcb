"""The machine likelihood of logged spills: the harmonic observer replayed on them, per hypothesis.

The observer's bank of censored harmonic EKFs already computes, tick by tick, the likelihood of
the monitor readings given a machine (latency, screening, transit) with the ripple, the bias and
E_0 marginalised out; its machine hypotheses (ObserverHypotheses) are batched in one pass. Fed the
logged intensity and committing the logged action (not its own), it scores each hypothesis on
exactly what the machine did; summed over spills, this is the marginal log-likelihood of each
machine given every spill logged so far.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np
import torch

from spill_hls.controllers.observer import HarmonicObserver, ObserverHypotheses, ObserverParams
from spill_hls.sim.config import SpillConfig


@dataclass(frozen=True)
class Replay:
    """What one replay of the logged spills gives: per spill and machine hypothesis the log-
    likelihood (K, G), the hypotheses' configs, and the observer after the last tick."""

    loglik: np.ndarray
    machines: list[SpillConfig]
    observer: HarmonicObserver
    residual: np.ndarray  #: (K, T) the observer's measured-minus-predicted current, A (0 in gaps)


def replay(
    intensity: np.ndarray,
    action: np.ndarray,
    base: SpillConfig,
    params: ObserverParams,
    hypotheses: ObserverHypotheses | None = None,
) -> Replay:
    """Run the observer built for `base` with `hypotheses` on logged spills (K, T) each."""
    obs = HarmonicObserver(base, params, hypotheses=hypotheses or ObserverHypotheses())
    obs.strict = False
    k_spills, ticks = intensity.shape
    obs.reset(SimpleNamespace(size=k_spills, dtype=torch.float64, device=torch.device("cpu"), config=base))
    s = torch.as_tensor(intensity, dtype=torch.float64)
    a = torch.as_tensor(action, dtype=torch.float64)
    residual = np.zeros((k_spills, ticks))
    with torch.no_grad():
        for k in range(ticks):
            obs.propose(s[:, k])
            residual[:, k] = obs._residual.numpy() if obs._residual.dim() == 1 else 0.0
            obs.commit(a[:, k])
    ll = obs._loglik.reshape(k_spills, obs._ng, -1)
    per_machine = torch.logsumexp(ll, 2) - math.log(ll.shape[2])
    return Replay(per_machine.numpy(), list(obs._machine_cfgs), obs, residual)


def replay_lines(
    intensity: np.ndarray,
    action: np.ndarray,
    machine: SpillConfig,
    params: ObserverParams,
    freqs: tuple[float, ...],
    prior_a: float = 0.4,
) -> tuple[np.ndarray, np.ndarray]:
    """The candidates for one ripple line `machine` lacks, scored in one batched pass: the bank's
    hypothesis axis becomes (no line, then each candidate) x mains frequency, the candidate's
    coefficients with a prior std of `prior_a` A at every frequency (not the ripple law's, whose
    1/f prior lets a low candidate absorb the slow wander of the disturbance) and no random walk
    (the no-line hypotheses' prior is 0, so their coefficients stay 0). Returns the per-spill
    log-likelihood of each (K, 1 + F) and each candidate's amplitude estimate (K, F), A."""
    from spill_hls.controllers.observer import bank_scale

    k_spills, ticks = intensity.shape
    probe = replace(
        machine, extra_lines=(*machine.extra_lines, freqs[0]), extra_amps=(*machine.extra_amps, 1.0)
    )
    obs = HarmonicObserver(probe, params)
    obs.strict = False
    obs.reset(SimpleNamespace(size=k_spills, dtype=torch.float64, device=torch.device("cpu"), config=probe))
    nb, nh, n = params.bank, obs._nh, obs._n
    groups = 1 + len(freqs)
    line = torch.as_tensor((0.0, *freqs), dtype=torch.float64)  # the no-line group's frequency is unused
    rel = torch.as_tensor(1.0 + bank_scale(params), dtype=torch.float64)
    omega = obs._omega[:nb].repeat(groups, 1).clone()  # (groups x NB, H)
    omega[:, nh - 1] = 2.0 * math.pi * (line[:, None] * rel[None, :]).reshape(-1)
    sd = np.concatenate([[0.0], np.full(len(freqs), prior_a)])
    var = torch.as_tensor(np.repeat(sd**2, nb), dtype=torch.float64)  # (groups x NB,)
    p0 = obs._p[:, :1].expand(k_spills, groups * nb, n, n).clone()
    for j in (nh - 1, 2 * nh - 1):  # the line's cos and sin
        p0[:, :, j, j] = var
    obs._omega, obs._p = omega, p0
    obs._x = obs._x[:, :1].expand(k_spills, groups * nb, n).clone()
    obs._loglik = torch.zeros(k_spills, groups * nb, dtype=torch.float64)
    obs._q = obs._q.clone()
    obs._q[nh - 1] = obs._q[2 * nh - 1] = 0.0
    s = torch.as_tensor(intensity, dtype=torch.float64)
    a = torch.as_tensor(action, dtype=torch.float64)
    with torch.no_grad():
        for k in range(ticks):
            obs.propose(s[:, k])
            obs.commit(a[:, k])
    ll = obs._loglik.reshape(k_spills, groups, nb)
    per_group = (torch.logsumexp(ll, 2) - math.log(nb)).numpy()
    x = obs._x.reshape(k_spills, groups, nb, n)
    w = torch.softmax(ll, 2)
    amp = (w * torch.hypot(x[..., nh - 1], x[..., 2 * nh - 1])).sum(2).numpy()
    return per_group, amp[:, 1:]
