"""Per-spill disturbances drawn from integer seeds: mains ripple, OU current noise, monitor noise.

A spill's disturbance is a pure function of (seed, config): each seed has its own numpy PCG64
generator (SeedSequence(seed)), and everything computed from its draws uses either per-spill
arrays of a fixed shape or exactly rounded element-wise + and x across spills, so a seed gives
the same spill bit for bit on CPU whatever batch it is drawn in.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from spill_hls.sim.config import SpillConfig


def _block_shape(n: int) -> tuple[int, int]:
    """(na, nb) with na * nb >= n and nb about sqrt(n): the phasor factorisation of the ripple."""
    nb = max(1, int(math.ceil(math.sqrt(n))))
    return int(math.ceil(n / nb)), nb


def _ripple_one(rng: np.random.Generator, cfg: SpillConfig, na: int, nb: int) -> np.ndarray:
    """One spill's ripple current (A) at the sub-step centres, (na * nb,), e^{iwt} = P[a] Q[b]."""
    f = np.asarray(cfg.harmonics, dtype=np.float64)
    spread = rng.random(f.size) * cfg.harmonic_spread
    spill_factor = cfg.spill_factor_lo + (cfg.spill_factor_hi - cfg.spill_factor_lo) * rng.random()
    phase = rng.random(f.size) * (2.0 * math.pi)
    mains = cfg.mains_freq + cfg.mains_jitter * rng.standard_normal()
    amp = cfg.ripple_amp * (f / cfg.ripple_ref_freq) ** cfg.ripple_exponent * spread * spill_factor
    omega = 2.0 * math.pi * f * (mains / cfg.mains_freq) * cfg.dt_sub   # rad per sub-step
    phase = phase + 0.5 * omega                                             # sub-step centres
    a = np.arange(na, dtype=np.float64) * nb
    b = np.arange(nb, dtype=np.float64)
    pa = omega[:, None] * a[None, :] + phase[:, None]                        # (H, na)
    qb = omega[:, None] * b[None, :]                                         # (H, nb)
    # sin(pa + qb) = sin(pa) cos(qb) + cos(pa) sin(qb): one (na, 2H) @ (2H, nb) product.
    left = np.concatenate([np.sin(pa) * amp[:, None], np.cos(pa) * amp[:, None]], axis=0)
    right = np.concatenate([np.cos(qb), np.sin(qb)], axis=0)
    return (left.T @ right).reshape(-1)


def draw_disturbance(seeds: Sequence[int], cfg: SpillConfig) -> tuple[np.ndarray, np.ndarray]:
    """Disturbance current (B, T*M), A, at the sub-step centres and monitor gain (B, T); float64."""
    n, b_count = cfg.steps, len(seeds)
    na, nb = _block_shape(n)
    ripple = np.empty((b_count, n))
    white = np.empty((n, b_count))        # time-major, so the OU recursion reads rows
    x0 = np.empty(b_count)
    meas = np.empty((b_count, cfg.cycles))
    for i, seed in enumerate(seeds):
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed))))
        ripple[i] = _ripple_one(rng, cfg, na, nb)[:n]
        x0[i] = rng.standard_normal()
        white[:, i] = rng.standard_normal(n)
        meas[i] = rng.standard_normal(cfg.cycles)
    # Exact AR(1) discretisation of the OU process, stationary start; element-wise only.
    rho = math.exp(-cfg.dt_sub / cfg.ou_tau)
    np.multiply(white, cfg.ou_sigma * math.sqrt(1.0 - rho * rho), out=white)
    x = x0 * cfg.ou_sigma
    for j in range(n):
        x = x * rho
        x = x + white[j]
        white[j] = x
    current = ripple + white.T
    meas = 1.0 + cfg.meas_noise * meas
    return current, meas


@dataclass(frozen=True)
class SpillBatch:
    """The disturbances of a set of spills, identified by their seeds, on a device and dtype.

    current: (B, T, M) disturbance current I_n in A (ripple + OU) at the sub-step centres;
    meas: (B, T) multiplicative monitor gain 1 + eps_k.
    """

    seeds: tuple[int, ...]
    config: SpillConfig
    current: torch.Tensor
    meas: torch.Tensor

    @classmethod
    def draw(cls, seeds: Iterable[int], config: SpillConfig | None = None, *,
             device: str | torch.device = "cpu", dtype: torch.dtype = torch.float32) -> SpillBatch:
        cfg = config or SpillConfig()
        seeds = tuple(int(s) for s in seeds)
        if not seeds:
            raise ValueError("SpillBatch.draw needs at least one seed")
        if dtype not in (torch.float32, torch.float64):
            raise ValueError(f"dtype must be torch.float32 or torch.float64, got {dtype}")
        cur, meas = draw_disturbance(seeds, cfg)
        cur_t = torch.from_numpy(cur).reshape(len(seeds), cfg.cycles, cfg.substeps)
        return cls(seeds, cfg, cur_t.to(device=device, dtype=dtype),
                   torch.from_numpy(meas).to(device=device, dtype=dtype))

    @property
    def size(self) -> int:
        return len(self.seeds)

    @property
    def device(self) -> torch.device:
        return self.current.device

    @property
    def dtype(self) -> torch.dtype:
        return self.current.dtype

    def __len__(self) -> int:
        return self.size
