"""The batched, differentiable spill model: one call of `step` is one 0.1 ms control cycle.

Within a cycle the action is held, so the M sub-steps are computed together on (B, M) tensors:
the screening low-pass and the transit-time kernel are linear recursions, folded at construction
into small matrices (one addmm and one mm per cycle), and the irreversible running minimum of the
separatrix size is a cummin. About a dozen torch ops per cycle, whatever M, which keeps both
the no-grad throughput and the autograd graph of a 430-cycle spill small.

Units: x = delta / delta0 (1 at the bare tune, 0 on the resonance); the stable action is
J_th = c0 x^2, the circulating fraction F = 1 - exp(-c0 x_eff^2), E = 1 - F.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import torch

from spill_hls.sim.config import SpillConfig
from spill_hls.sim.disturbance import SpillBatch


def nominal_current(cfg: SpillConfig) -> np.ndarray:
    """Screened current (A) at the end of each sub-step that makes F fall linearly, (T*M,)."""
    t = np.arange(1, cfg.steps + 1, dtype=np.float64) / cfg.steps
    j_nom = -np.log(1.0 - cfg.f0 + (cfg.f0 - cfg.f_end) * t)
    return cfg.i_span * (1.0 - np.sqrt(j_nom / cfg.c0))


def programmed_ramp(cfg: SpillConfig) -> np.ndarray:
    """Commanded ramp per sub-step (A), (T*M,): the nominal current, pre-compensated for the
    screening low-pass when cfg.ramp_precompensate (so the screened current is exactly nominal)."""
    nom = nominal_current(cfg)
    if not cfg.ramp_precompensate:
        return nom
    alpha = 1.0 - math.exp(-2.0 * math.pi * cfg.f_screen * cfg.dt_sub)
    prev = np.concatenate([[0.0], nom[:-1]])
    return np.clip((nom - (1.0 - alpha) * prev) / alpha, 0.0, cfg.current_max)


def transit_chains(cfg: SpillConfig) -> list[tuple[float, int, float]]:
    """(fraction, shape k, per-sub-step rate beta) of each transit channel (fast, then slow)."""
    chains = [(1.0 - cfg.slow_fraction, cfg.transit_shape, cfg.transit_shape * cfg.dt_sub / cfg.transit_mean)]
    if cfg.slow_fraction > 0.0:
        chains.append((cfg.slow_fraction, cfg.slow_shape, cfg.slow_shape * cfg.dt_sub / cfg.slow_mean))
    return chains


def _transit_system(cfg: SpillConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One sub-step of the compartments: c' = A c + b r, out = h . c (before the update).

    Each channel is a chain of k first-order lags (a gamma kernel of integer shape k, mean k/beta
    sub-steps); every compartment passes beta of its content on, so mass is conserved.
    """
    chains = transit_chains(cfg)
    nc = sum(k for _, k, _ in chains)
    a, b, h = np.zeros((nc, nc)), np.zeros(nc), np.zeros(nc)
    i = 0
    for frac, k, beta in chains:
        b[i] = frac
        for j in range(k):
            a[i + j, i + j] = 1.0 - beta
            if j > 0:
                a[i + j, i + j - 1] = beta
        h[i + k - 1] = beta
        i += k
    return a, b, h


def cycle_matrices(cfg: SpillConfig) -> tuple[np.ndarray, np.ndarray]:
    """The two linear maps of one cycle, float64.

    wf (M+1, M+1): [I_f0 / I_span, I_cmd_1..M] -> [-I_f,m / I_span per sub-step, I_f,M / I_span]
    wt (1+M+nc, 1+nc): [E_prev, E_1..M, compartments] -> [cycle's release / R_nom, compartments']
    """
    m = cfg.substeps
    p = math.exp(-2.0 * math.pi * cfg.f_screen * cfg.dt_sub)
    alpha = 1.0 - p
    wf = np.zeros((m + 1, m + 1))
    for col in range(m):
        wf[0, col] = -(p ** (col + 1))
        for j in range(col + 1):
            wf[1 + j, col] = -alpha * p ** (col - j) / cfg.i_span
    wf[:, m] = -wf[:, m - 1]
    a, b, h = _transit_system(cfg)
    nc = a.shape[0]
    nin = 1 + m + nc
    state = np.zeros((nc, nin))
    state[:, 1 + m :] = np.eye(nc)
    out = np.zeros(nin)
    for j in range(m):
        r = np.zeros(nin)
        r[1 + j], r[j] = 1.0, -1.0  # r_j = E_j - E_{j-1}
        out += h @ state
        state = a @ state + np.outer(b, r)
    wt = np.concatenate([out[None, :] / cfg.r_nom, state], axis=0).T
    return wf, wt


def transit_cycle_system(cfg: SpillConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The transit compartments over one cycle for a release spread evenly over its sub-steps.

    With r the cycle's release (fraction of the beam) and c the compartments at the cycle's start:
    c' = a c + b r and the cycle's exit, in units of R_nom (the observed s before monitor noise),
    is h . c + d r. Derived from `cycle_matrices`, so it is the model's own transit, not a copy.
    Returns (a (nc, nc), b (nc,), h (nc,), d scalar array).
    """
    m = cfg.substeps
    _, wt = cycle_matrices(cfg)  # (1+M+nc, 1+nc): inputs -> [exit, comp']
    spread = np.arange(1, m + 1, dtype=np.float64) / m  # E_j - E_prev = (j/M) r
    gain = spread @ wt[1 : 1 + m, :]  # response to r, (1+nc,)
    comp = wt[1 + m :, :]  # (nc, 1+nc)
    return comp[:, 1:].T.copy(), gain[1:].copy(), comp[:, 0].copy(), np.asarray(gain[0])


@dataclass(kw_only=True)
class ActuatorState:
    """The commanded-current path of B spills: what a controller can replay from its own actions."""

    cycle: int
    i_f: torch.Tensor  #: (1, B) screened current / I_span at the end of the last cycle
    current: torch.Tensor  #: (B,) commanded current at the end of the last cycle
    pending: list[torch.Tensor] = field(default_factory=list)  #: actions still in the latency

    def detach_(self) -> None:
        """Cut the autograd history of every tensor of the state (truncated backpropagation)."""
        for name, value in vars(self).items():
            if isinstance(value, torch.Tensor):
                setattr(self, name, value.detach())
            elif isinstance(value, list):
                setattr(self, name, [v.detach() if isinstance(v, torch.Tensor) else v for v in value])


@dataclass(kw_only=True)
class SpillState(ActuatorState):
    """Everything that evolves during a spill, for B spills, stored feature-major ((n, B) tensors,
    so every slice the step takes is contiguous and the cycle maps are wide matrix products)."""

    drive: torch.Tensor  #: (T, M+1, B) 1 - I_n / I_span per sub-step, last row 0
    meas: torch.Tensor  #: (T, B) monitor gain
    x: torch.Tensor  #: (1, B) running minimum of delta / delta0
    e: torch.Tensor  #: (1, B) E = exp(-c0 x^2) at the end of the last cycle
    comp: torch.Tensor  #: (nc, B) contents of the transit compartments


class SpillModel:
    """The spill model for one configuration on one device and dtype."""

    def __init__(
        self,
        config: SpillConfig | None = None,
        *,
        device: str | torch.device = "cpu",
        dtype: torch.dtype = torch.float32,
    ) -> None:
        self.config = cfg = config or SpillConfig()
        self.device, self.dtype = torch.device(device), dtype
        wf, wt = cycle_matrices(cfg)

        def t(a: np.ndarray) -> torch.Tensor:
            return torch.as_tensor(a, dtype=dtype, device=self.device).contiguous()

        self.wf_t, self.wt_t = t(wf.T), t(wt.T)  # act on (n, B) columns
        ramp = programmed_ramp(cfg).reshape(cfg.cycles, cfg.substeps)
        self.ramp = t(ramp)  # (T, M) commanded
        self._ramp_col = t(ramp[:, :, None])  # (T, M, 1)
        self.ramp_cycle = t(ramp[:, -1])
        self.nominal = t(nominal_current(cfg).reshape(cfg.cycles, cfg.substeps)[:, -1])
        self.n_comp = wt.shape[1] - 1

    @classmethod
    def for_spills(cls, spills: SpillBatch) -> SpillModel:
        return cls(spills.config, device=spills.device, dtype=spills.dtype)

    def initial_state(self, spills: SpillBatch) -> SpillState:
        """State at the start of the spill; the separatrix just encloses the beam (F <= F0)."""
        cfg = self.config
        if spills.config != cfg:
            raise ValueError("the spills were drawn with another SpillConfig than this model's")
        cur = spills.current.to(device=self.device, dtype=self.dtype)
        b, m = cur.shape[0], cfg.substeps
        drive = torch.zeros(cfg.cycles, m + 1, b, device=self.device, dtype=self.dtype)
        drive[:, :m, :] = cur.permute(1, 2, 0)
        drive[:, :m, :].mul_(-1.0 / cfg.i_span).add_(1.0)
        meas = spills.meas.to(device=self.device, dtype=self.dtype).transpose(0, 1).contiguous()
        first_if = float(nominal_current(cfg)[0]) / cfg.i_span
        x0 = torch.clamp(drive[0, :1, :] - first_if, 0.0, 1.0)
        act = self.initial_actuator(b)
        return SpillState(
            cycle=0,
            i_f=act.i_f,
            current=act.current,
            pending=act.pending,
            drive=drive,
            meas=meas,
            x=x0,
            e=torch.exp(x0.square() * -cfg.c0),
            comp=torch.zeros(self.n_comp, b, device=self.device, dtype=self.dtype),
        )

    def initial_actuator(self, batch: int) -> ActuatorState:
        """The commanded-current path at the start of a spill (no action yet, nothing screened)."""
        zeros = torch.zeros(batch, device=self.device, dtype=self.dtype)
        return ActuatorState(
            cycle=0,
            i_f=torch.zeros(1, batch, device=self.device, dtype=self.dtype),
            current=zeros,
            pending=[zeros] * (self.config.latency - 1),
        )

    def actuate(
        self, state: ActuatorState, action: torch.Tensor, base: torch.Tensor | None = None
    ) -> torch.Tensor:
        """The cycle's control part of z = delta / delta0 from the newest action; updates `state`.

        Clip, latency, slew limit, rail and screening, exactly as the plant applies them: returns
        (M+1, B), rows 0..M-1 = -I_f / I_span per sub-step, row M = I_f / I_span at the cycle's
        end, plus `base` if given (the plant passes its drive, whose row M is 0, in one addmm).
        Does not advance `state.cycle`.
        """
        cfg, k = self.config, state.cycle
        if k >= cfg.cycles:
            raise IndexError(f"the spill has only {cfg.cycles} cycles")
        a = action if action.dim() == 1 else action.reshape(-1)
        if cfg.clip is not None:
            a = torch.clamp(a, -cfg.clip, cfg.clip)
        if state.pending:
            state.pending.append(a)
            a = state.pending.pop(0)
        if cfg.slew is not None:
            target = self.ramp_cycle[k] + a
            cmd_end = state.current + torch.clamp(target - state.current, -cfg.slew, cfg.slew)
            a = cmd_end - self.ramp_cycle[k]
        cmd = torch.clamp(self._ramp_col[k] + a, 0.0, cfg.current_max)  # (M, B)
        u = torch.cat([state.i_f, cmd])
        z = self.wf_t @ u if base is None else torch.addmm(base, self.wf_t, u)  # (M+1, B)
        state.i_f, state.current = z[cfg.substeps :], cmd[cfg.substeps - 1]
        return z

    def step(self, state: SpillState, action: torch.Tensor) -> torch.Tensor:
        """Advance one cycle with the controller's newest action (A, shape (B,)); return s (B,).

        The action takes effect `latency` cycles after the cycle whose sample it answered: with
        latency 1 it is applied, held, during this cycle.
        """
        cfg, k, m = self.config, state.cycle, self.config.substeps
        z = self.actuate(state, action, base=state.drive[k])  # (M+1, B)
        x = torch.clamp(torch.minimum(torch.cummin(z[:m], 0).values, state.x), min=0.0)
        e = torch.exp(x.square() * -cfg.c0)
        v = self.wt_t @ torch.cat([state.e, e, state.comp])  # (1+nc, B)
        state.x, state.e, state.comp = x[m - 1 :], e[m - 1 :], v[1:]
        state.cycle = k + 1
        return v[0] * state.meas[k]
