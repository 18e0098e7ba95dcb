"""A linear recurrent controller: a bank of damped complex modes driven by the error and the
previous action, read out by a small tanh MLP (plus a linear path).

Why: distilled from the observer, GRUs of 16 and 64 units both stop near 0.80 SDF and cannot fit
even 100 training spills (bench/results/observer.md), while the observer's action is mostly a
prediction of the mains ripple, a sum of sinusoids at known lines. A gated, saturating cell holds
such oscillations poorly; a linear mode z <- lambda z + b.u with lambda = exp(-r + i theta) is
exactly a resonator (theta at a line), an integrator (theta = 0, r small) or a filter, so the
structure the observer needs is there from the start (a linear recurrent unit, Orvieto et al.
2023, initialised at the spill model's mains lines). Its modes start at the lines of
`SpillConfig().harmonics`, slow real modes (`slow_taus`, five by default) and `free` modes
spread up to 2 kHz; all decay rates, frequencies and input weights are trained. Each tick costs
one complex multiply-add per mode and the MLP; over a recorded sequence it is one FFT convolution
(`sequence_actions`).
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import nn

from spill_hls.controllers.base import TorchController, limit_action

#: Time constants (s) of the slow real modes (the default `slow_taus`).
SLOW_TAUS = (1e-3, 3e-3, 1e-2, 3e-2, 1e-1)
#: Amperes per unit of the previous-action input (actions are a few A, errors a few tenths).
ACTION_SCALE = 0.3


class LRUController(TorchController):
    kind = "lru"

    def __init__(
        self,
        width: int = 64,
        free: int = 16,
        lines: tuple[float, ...] | list[float] | None = None,
        line_tau: float = 0.05,
        dt: float = 1e-4,
        clip: float | None = None,
        slow_taus: tuple[float, ...] | list[float] = SLOW_TAUS,
    ) -> None:
        super().__init__(clip)
        if lines is None:
            from spill_hls.sim import SpillConfig

            lines = SpillConfig().harmonics
        if not (isinstance(width, int) and 1 <= width <= 1024):
            raise ValueError(f"width must be an integer in [1, 1024], got {width!r}")
        if not (isinstance(free, int) and 0 <= free <= 1024):
            raise ValueError(f"free must be an integer in [0, 1024], got {free!r}")
        if not (0 < dt < 1 and 0 < line_tau < 100) or not all(0 < f < 0.5 / dt for f in lines):
            raise ValueError("lines must lie in (0, Nyquist), dt in (0, 1) s and line_tau in (0, 100) s")
        if not all(dt < t < 100 for t in slow_taus):
            raise ValueError(f"slow_taus must lie in (dt, 100) s, got {list(slow_taus)}")
        self.width, self.free, self.line_tau, self.dt = width, free, float(line_tau), float(dt)
        self.lines = tuple(float(f) for f in lines)
        self.slow_taus = tuple(float(t) for t in slow_taus)
        if not (self.lines or self.slow_taus or free):
            raise ValueError("an LRU needs at least one mode (a line, a slow mode or a free one)")
        gen = torch.Generator().manual_seed(0)  # the free modes' start is part of the architecture
        free_theta = torch.rand(free, generator=gen) * 2 * math.pi * 2000.0 * dt
        theta = torch.cat(
            [
                torch.tensor([2 * math.pi * f * dt for f in self.lines]),
                torch.zeros(len(self.slow_taus)),
                free_theta,
            ]
        )
        tau = torch.tensor([line_tau] * len(self.lines) + list(self.slow_taus) + [5e-3] * free)
        self.modes = n = theta.numel()
        self.log_rate = nn.Parameter(torch.log(dt / tau))  # decay per tick r = dt / tau
        self.theta = nn.Parameter(theta)
        self.b_re = nn.Parameter(0.3 * torch.randn(n, 2, generator=gen))
        self.b_im = nn.Parameter(0.3 * torch.randn(n, 2, generator=gen))
        self.read = nn.Sequential(nn.Linear(2 * n + 2, width), nn.Tanh(), nn.Linear(width, 1))
        self.linear = nn.Linear(2 * n + 2, 1)

    def poles(self) -> tuple[torch.Tensor, torch.Tensor]:
        """lambda of every mode (complex, |lambda| < 1) and its input gain 1 - |lambda| (so a mode's
        steady response to a resonant input is of the input's size)."""
        decay = torch.exp(-torch.exp(self.log_rate))
        return torch.polar(decay, self.theta), 1.0 - decay

    def _drive(self, u: torch.Tensor) -> torch.Tensor:
        """What the input u (..., 2) adds to every mode, (..., modes) complex."""
        _, gain = self.poles()
        return torch.complex(u @ self.b_re.T, u @ self.b_im.T) * gain

    def _readout(self, z: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        f = torch.cat([z.real, z.imag, u], -1)
        return (self.read(f) + self.linear(f)).squeeze(-1)

    def _inputs(self, e: torch.Tensor, prev: torch.Tensor) -> torch.Tensor:
        """(error, scaled previous action) in the parameters' dtype (spills may be float64)."""
        return torch.stack([e, ACTION_SCALE * prev], -1).to(self.b_re.dtype)

    def reset_state(self, batch: int, device: torch.device, dtype: torch.dtype) -> None:
        self._z = torch.zeros(batch, self.modes, device=device, dtype=self.b_re.dtype.to_complex())
        self._prev_action = torch.zeros(batch, device=device, dtype=dtype)

    def mode_states(self) -> torch.Tensor:
        """The modes' state after the last step, (batch, 2 * modes): real parts, then imaginary."""
        return torch.cat([self._z.real, self._z.imag], -1)

    def take_applied(self, applied: torch.Tensor) -> None:
        """The action actually applied this tick (another controller's, under DAgger) is the next
        tick's previous-action input."""
        self._prev_action = applied

    def step_error(self, e: torch.Tensor) -> torch.Tensor:
        u = self._inputs(e, self._prev_action.to(e))
        lam, _ = self.poles()
        self._z = lam * self._z + self._drive(u)
        a = self._readout(self._z, u).to(e.dtype)
        self._prev_action = limit_action(a, self.clip)
        return a

    def sequence_actions(self, errors: torch.Tensor, prev: torch.Tensor) -> torch.Tensor:
        """Actions (B, T) over recorded sequences of errors and previous actions, before the limiter:
        the same as T calls of `step_error` (to float rounding), the modes as one FFT convolution."""
        u = self._inputs(errors, prev)
        lam, _ = self.poles()
        v = self._drive(u)  # (B, T, modes)
        steps = errors.shape[1]
        powers = torch.exp(torch.arange(steps, dtype=self.b_re.dtype)[:, None] * torch.log(lam)[None, :])
        n = 2 * steps
        z = torch.fft.ifft(torch.fft.fft(v, n=n, dim=1) * torch.fft.fft(powers, n=n, dim=0), dim=1)[:, :steps]
        return self._readout(z.to(v.dtype), u).to(errors.dtype)

    def summary(self) -> str:
        lines = len(self.lines)
        return (
            f"LRU(modes={self.modes}: {lines} lines, {len(self.slow_taus)} slow, {self.free} free; "
            f"width={self.width}): {self.parameter_count():,} parameters"
        )

    def hyperparameters(self) -> dict[str, Any]:
        return {
            "width": self.width,
            "free": self.free,
            "lines": list(self.lines),
            "line_tau": self.line_tau,
            "dt": self.dt,
            "slow_taus": list(self.slow_taus),
        }
