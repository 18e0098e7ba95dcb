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
from dataclasses import dataclass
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
