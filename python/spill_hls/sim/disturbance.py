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


def _lines_current(
    amp: np.ndarray, freq: np.ndarray, phase: np.ndarray, ratio: float, cfg: SpillConfig, na: int, nb: int
) -> np.ndarray:
    """Sum of amp sin(omega t + phase) at the sub-step centres, (na * nb,): e^{iwt} = P[a] Q[b]."""
    omega = 2.0 * math.pi * freq * ratio * cfg.dt_sub  # rad per sub-step
    phase = phase + 0.5 * omega  # sub-step centres
    a = np.arange(na, dtype=np.float64) * nb
    b = np.arange(nb, dtype=np.float64)
    pa = omega[:, None] * a[None, :] + phase[:, None]  # (H, na)
    qb = omega[:, None] * b[None, :]  # (H, nb)
    # sin(pa + qb) = sin(pa) cos(qb) + cos(pa) sin(qb): one (na, 2H) @ (2H, nb) product.
    left = np.concatenate([np.sin(pa) * amp[:, None], np.cos(pa) * amp[:, None]], axis=0)
    right = np.concatenate([np.cos(qb), np.sin(qb)], axis=0)
    return (left.T @ right).reshape(-1)


def _ripple_one(
    rng: np.random.Generator, cfg: SpillConfig, na: int, nb: int, extra: np.random.Generator | None = None
) -> np.ndarray:
    """One spill's ripple current (A) at the sub-step centres, (na * nb,).

    The extra lines (cfg.extra_lines) take their phases from their own generator `extra`, so a
    machine with extra lines has the same harmonics, current noise and monitor noise per seed as
    one without; they share the spill's ripple factor and mains frequency.
    """
    f = np.asarray(cfg.harmonics, dtype=np.float64)
    spread = rng.random(f.size) * cfg.harmonic_spread
    spill_factor = cfg.spill_factor_lo + (cfg.spill_factor_hi - cfg.spill_factor_lo) * rng.random()
    phase = rng.random(f.size) * (2.0 * math.pi)
    mains = cfg.mains_freq + cfg.mains_jitter * rng.standard_normal()
    amp = cfg.ripple_amp * (f / cfg.ripple_ref_freq) ** cfg.ripple_exponent * spread * spill_factor
    ripple = _lines_current(amp, f, phase, mains / cfg.mains_freq, cfg, na, nb)
    if cfg.extra_lines and extra is not None:
        fx = np.asarray(cfg.extra_lines, dtype=np.float64)
        ax = np.asarray(cfg.extra_amps, dtype=np.float64) * spill_factor
        ripple = ripple + _lines_current(
            ax, fx, extra.random(fx.size) * (2.0 * math.pi), mains / cfg.mains_freq, cfg, na, nb
        )
    return ripple


class _OUMaps:
    """Exact AR(1) discretisation of the OU process as two per-spill matrix products.

    With the sub-steps in blocks of nb: x = local response of each block (zero start) plus the
    carry from the previous block's end; the carries themselves are one triangular product.
    """

    def __init__(self, cfg: SpillConfig, na: int, nb: int) -> None:
        rho = math.exp(-cfg.dt_sub / cfg.ou_tau)
        lag = np.arange(nb)[:, None] - np.arange(nb)[None, :]
        self.local = np.where(lag >= 0, rho ** np.maximum(lag, 0), 0.0).T  # w @ local
        self.decay = rho ** np.arange(1, nb + 1)  # (nb,)
        blk = np.arange(na)[:, None] - np.arange(na)[None, :]
        self.carry = np.where(blk >= 0, rho ** (nb * np.maximum(blk, 0)), 0.0)  # (na, na)
        self.gain = cfg.ou_sigma * math.sqrt(1.0 - rho * rho)
        self.sigma = cfg.ou_sigma

    def __call__(self, x0: float, white: np.ndarray) -> np.ndarray:
        """(na, nb) OU path from the stationary start x0 (unit normal) and unit white noise."""
        y = (white * self.gain) @ self.local  # (na, nb), each block from zero
        ends = y[:, -1].copy()
        ends[0] += self.decay[-1] * x0 * self.sigma
        c = self.carry @ ends  # x at the end of each block
        prev = np.concatenate([[x0 * self.sigma], c[:-1]])
        return y + prev[:, None] * self.decay[None, :]


def draw_disturbance(seeds: Sequence[int], cfg: SpillConfig) -> tuple[np.ndarray, np.ndarray]:
    """Disturbance current (B, T*M), A, at the sub-step centres and monitor gain (B, T); float64.

    Every spill is computed alone from its own generator, with arrays of the same shapes for
    every seed, so the result of a seed does not depend on the batch.
    """
    n, b_count = cfg.steps, len(seeds)
    na, nb = _block_shape(n)
    ou = _OUMaps(cfg, na, nb)
    current = np.empty((b_count, n))
    meas = np.empty((b_count, cfg.cycles))
    for i, seed in enumerate(seeds):
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed))))
        extra = (
            np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), 1])))
            if cfg.extra_lines
            else None
        )
        ripple = _ripple_one(rng, cfg, na, nb, extra)
        x0 = float(rng.standard_normal())
        white = rng.standard_normal(na * nb, dtype=np.float32).astype(np.float64)
        current[i] = (ripple + ou(x0, white.reshape(na, nb)).reshape(-1))[:n]
        meas[i] = rng.standard_normal(cfg.cycles, dtype=np.float32)
    meas *= cfg.meas_noise
    meas += 1.0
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
    def draw(
        cls,
        seeds: Iterable[int],
        config: SpillConfig | None = None,
        *,
        device: str | torch.device = "cpu",
        dtype: torch.dtype = torch.float32,
    ) -> SpillBatch:
        cfg = config or SpillConfig()
        seeds = tuple(int(s) for s in seeds)
        if not seeds:
            raise ValueError("SpillBatch.draw needs at least one seed")
        if dtype not in (torch.float32, torch.float64):
            raise ValueError(f"dtype must be torch.float32 or torch.float64, got {dtype}")
        cur, meas = draw_disturbance(seeds, cfg)
        cur_t = torch.from_numpy(cur).reshape(len(seeds), cfg.cycles, cfg.substeps)
        return cls(
            seeds,
            cfg,
            cur_t.to(device=device, dtype=dtype),
            torch.from_numpy(meas).to(device=device, dtype=dtype),
        )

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
