"""The harmonic observer: a causal, model-based controller that predicts the mains ripple.

Each tick it (1) inverts the transit: a small Kalman filter on the model's own transit
compartments estimates the beam still in transit, so the beam released so far is the observed
exits plus that; (2) turns the released beam into the separatrix position x = sqrt(-ln E / c0)
(E = E_0 + released), which, with the screened control current replayed from its own actions
through the model's actuator, measures the disturbance current whenever the beam is extracting
and bounds it during a gap; (3) regresses that on cos/sin of the mains harmonics, a bias and the
unknown initial E_0 with an extended Kalman filter (gaps as censored, truncated-Gaussian
measurements), one filter per mains-frequency hypothesis, mixed by likelihood; (4) acts like the
oracle on the ripple it predicts for the cycle in which the action takes effect.

It sees only s_0..s_k, its own past actions and the tick index, plus the constants of the
SpillConfig it was built for (stored in model.pt). Design and measured worth of each part:
shared review "observer-2026-12-15" and bench/results/observer.md.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
import torch

from spill_hls.controllers.base import TorchController, limit_action
from spill_hls.errors import ConfigMismatchError
from spill_hls.sim.config import SpillConfig
from spill_hls.sim.model import SpillModel, transit_cycle_system

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


@dataclass(frozen=True)
class ObserverParams:
    """The observer's tunable constants (what `spill-hls train observer` searches).

    The defaults are builtin:observer's: two rounds of search on 1000 training spills
    (models/README.md).
    """

    bank: int = 9                  #: mains-frequency hypotheses (odd: the nominal is one of them)
    bank_span: float = 0.012       #: the outermost hypotheses, relative to the nominal frequency
    release_std: float = 0.195     #: prior std of one cycle's release, R_nom units
    gate: float = 0.0108           #: release (R_nom) above which a cycle counts as extracting
    noise_scale: float = 8.0       #: inflation of the released-beam variance (its errors are coloured)
    noise_floor: float = 0.1       #: current-domain measurement noise floor, A
    drift: float = 0.0036          #: random walk of a harmonic coefficient per tick, x its prior std
    bias_std: float = 0.072        #: prior std of the slow disturbance (bias), A
    bias_drift: float = 0.000864   #: its random walk per tick, A
    e0_mean: float = 0.0488        #: prior of the beam fraction outside the separatrix at the start
    e0_std: float = 0.0100
    forget: float = 1.0            #: per-tick forgetting of the hypotheses' log-likelihoods
    bias_gain: float = 0.5         #: share of the estimated bias the action cancels
    nowcast: float = 0.336         #: share of the newest (lag-0) residual current the action cancels

    def __post_init__(self) -> None:
        def need(ok: bool, what: str) -> None:
            if not ok:
                raise ValueError(f"ObserverParams.{what}")
        for f in fields(self):
            v = getattr(self, f.name)
            need(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v),
                 f"{f.name} must be a finite number, got {v!r}")
        need(isinstance(self.bank, int) and 1 <= self.bank <= 64, f"bank must be in [1, 64], got {self.bank}")
        need(0.0 <= self.bank_span < 0.2, f"bank_span must be in [0, 0.2), got {self.bank_span}")
        need(self.release_std > 0, "release_std must be > 0")
        need(self.noise_scale > 0 and self.noise_floor > 0, "noise_scale and noise_floor must be > 0")
        need(min(self.drift, self.bias_std, self.bias_drift, self.gate) >= 0,
             "drift, bias_std, bias_drift and gate must be >= 0")
        need(0.0 < self.e0_mean < 1.0 and self.e0_std > 0, "e0_mean must be in (0, 1), e0_std > 0")
        need(0.0 < self.forget <= 1.0, f"forget must be in (0, 1], got {self.forget}")

    def replace(self, **changes: Any) -> ObserverParams:
        return ObserverParams(**{**asdict(self), **changes})


def ripple_prior_std(cfg: SpillConfig) -> np.ndarray:
    """Prior std (A) of each cos and sin coefficient of the ripple lines, from the ripple law."""
    f = np.asarray(cfg.harmonics, dtype=np.float64)
    base = cfg.ripple_amp * (f / cfg.ripple_ref_freq) ** cfg.ripple_exponent
    spread2 = cfg.harmonic_spread ** 2 / 3.0                       # E[U(0, s)^2]
    lo, hi = cfg.spill_factor_lo, cfg.spill_factor_hi
    factor2 = (lo * lo + lo * hi + hi * hi) / 3.0                   # E[U(lo, hi)^2]
    return np.sqrt(base * base * spread2 * factor2 / 2.0)          # A sin + B cos: E[A^2] / 2 each


class HarmonicObserver(TorchController):
    """Model-based ripple observer and feed-forward; a controller like the PID (see module doc)."""

    kind = "observer"

    def __init__(self, config: SpillConfig | dict[str, Any] | None = None,
                 params: ObserverParams | dict[str, Any] | None = None,
                 clip: float | None = None) -> None:
        super().__init__(clip)
        if isinstance(config, dict):
            config = SpillConfig(**config)
        if isinstance(params, dict):
            params = ObserverParams(**params)
        self.config = config or SpillConfig()
        self.params = params or ObserverParams()
        #: refuse spills drawn for another SpillConfig (the robustness study turns this off)
        self.strict = True

    # --- model.pt ------------------------------------------------------------------------------
    def hyperparameters(self) -> dict[str, Any]:
        cfg = self.config.to_dict()
        cfg["harmonics"] = list(cfg["harmonics"])
        return {"config": cfg, "params": asdict(self.params)}

    def parameter_count(self) -> int:
        return len(fields(ObserverParams))

    def summary(self) -> str:
        p = self.params
        return (f"OBSERVER({p.bank} mains hypotheses +-{100 * p.bank_span:g} %, "
                f"{len(self.config.harmonics)} harmonics, latency {self.config.latency}): "
                f"{self.parameter_count()} constants")

    # --- the loop ------------------------------------------------------------------------------
    def reset(self, spills: Any) -> None:
        theirs = getattr(spills, "config", self.config)
        if self.strict and theirs != self.config:
            differ = [f for f in SpillConfig.field_names() if getattr(theirs, f) != getattr(self.config, f)]
            raise ConfigMismatchError(
                f"the spills were drawn for another SpillConfig than the observer was built for "
                f"({', '.join(differ)} differ); build it for that config, or set strict = False to "
                f"study the mismatch")
        self._out_dtype = getattr(spills, "dtype", torch.float32)
        self.reset_state(int(spills.size), torch.device(getattr(spills, "device", "cpu")),
                         torch.float64)

    def reset_state(self, batch: int, device: torch.device, dtype: torch.dtype) -> None:
        cfg, p = self.config, self.params
        dtype = torch.float64
        self._out_dtype = getattr(self, "_out_dtype", torch.float32)
        opts = {"device": device, "dtype": dtype}
        self._k = 0
        self._plant = SpillModel(cfg, device=device, dtype=dtype)
        self._act = self._plant.initial_actuator(batch)
        self._i_f_end = torch.zeros(batch, **opts)                   # I_f / I_span, end of cycle k-1
        # transit filter: state [compartments (R_nom units) at the start of cycle k, r_k, r_{k-1}]
        a, b, h, d = transit_cycle_system(cfg)
        nc = a.shape[0]
        self._nc = nc
        f = np.zeros((nc + 2, nc + 2))
        f[:nc, :nc], f[:nc, nc] = a, b
        f[nc + 1, nc] = 1.0                                           # r_k becomes r_{k-1}
        self._tf = torch.as_tensor(f, **opts)
        self._th = torch.as_tensor(np.concatenate([h, [float(d)], [0.0]]) * cfg.r_nom, **opts)
        self._tq = torch.zeros(nc + 2, nc + 2, **opts)
        self._tq[nc, nc] = p.release_std ** 2
        self._tx = torch.zeros(batch, nc + 2, **opts)
        self._tx[:, nc] = 1.0
        self._tp = self._tq.expand(batch, nc + 2, nc + 2).clone()
        self._exits = torch.zeros(batch, **opts)                      # sum of s so far (R_nom units)
        self._exit_var = torch.zeros(batch, **opts)
        # harmonic regression bank: state [cos (H), sin (H), bias, E_0] per mains hypothesis
        freqs = torch.as_tensor(cfg.harmonics, **opts)
        nh = freqs.numel()
        scale = (torch.linspace(-p.bank_span, p.bank_span, p.bank, **opts) if p.bank > 1
                 else torch.zeros(1, **opts))
        self._omega = 2.0 * math.pi * (1.0 + scale)[:, None] * freqs[None, :]    # (NB, H) rad/s
        n = 2 * nh + 2
        self._n, self._nh = n, nh
        sd = torch.as_tensor(ripple_prior_std(cfg), **opts)
        prior = torch.cat([sd, sd, torch.tensor([p.bias_std, p.e0_std], **opts)])
        self._q = torch.cat([(p.drift * sd) ** 2, (p.drift * sd) ** 2,
                             torch.tensor([p.bias_drift ** 2, 0.0], **opts)])
        self._x = torch.zeros(batch, p.bank, n, **opts)
        self._x[..., n - 1] = p.e0_mean
        self._p = torch.diag(prior ** 2).expand(batch, p.bank, n, n).clone()
        self._loglik = torch.zeros(batch, p.bank, **opts)
        self._residual = torch.zeros(batch, **opts)

    def step_error(self, e: torch.Tensor) -> torch.Tensor:
        a = self.propose(e + 1.0)
        self.commit(a)
        return a.to(self._out_dtype)

    @torch.no_grad()
    def propose(self, s: torch.Tensor) -> torch.Tensor:
        """Take the newest sample s_k and return the observer's action for it (float64).

        Call `commit` with the action actually applied before the next sample: a controller
        built on the observer (a residual network, a student) may apply another one.
        """
        self._observe(s.detach().to(torch.float64))
        return self._predict_action()

    @torch.no_grad()
    def commit(self, applied: torch.Tensor) -> None:
        """Replay the commanded-current path of the cycle to come with the action applied."""
        a = applied.detach().to(torch.float64)
        self._i_f_end = self._act.i_f[0].clone()                      # end of cycle k
        if self._act.cycle < self.config.cycles:
            self._plant.actuate(self._act, limit_action(a, self.clip))
            self._act.cycle += 1
        self._k += 1

    # --- the parts ---------------------------------------------------------------------------

    def _observe(self, s: torch.Tensor) -> None:
        """Tick k: the transit filter takes s_k; the bank takes cycle k-1's separatrix (lag 1)."""
        cfg, p, nc = self.config, self.params, self._nc
        if self._k == 0:
            self._plant.actuate(self._act, torch.zeros_like(s))       # cycle 0 runs on no action
            self._act.cycle = 1
        # transit filter update with y_k = s_k
        ph = torch.einsum("bij,j->bi", self._tp, self._th)
        var_y = torch.einsum("bi,i->b", ph, self._th) + (cfg.meas_noise * s.clamp(min=0.05)) ** 2 + 1e-6
        gain = ph / var_y[:, None]
        self._tx = self._tx + gain * (s - self._tx @ self._th)[:, None]
        self._tp = self._tp - gain[:, :, None] * ph[:, None, :]
        released_k, released_prev = self._tx[:, nc], self._tx[:, nc + 1]
        transit = self._tx[:, :nc].sum(1)                              # at the end of cycle k-1
        transit_var = self._tp[:, :nc, :nc].sum((1, 2))
        if self._k > 0:
            y = (self._exits + transit) * cfg.r_nom                   # released by the end of k-1
            y_var = (self._exit_var + transit_var) * cfg.r_nom ** 2
            extracting = (released_prev > p.gate) & (released_k > p.gate)
            self._update_bank(self._k - 1, y, y_var, extracting)
        self._exits = self._exits + s
        if p.nowcast > 0.0:
            comp_end = self._tx[:, :nc] @ self._tf[:nc, :nc].T + self._tx[:, nc:nc + 1] * self._tf[:nc, nc]
            y_now = (self._exits + comp_end.sum(1)) * cfg.r_nom
            self._residual = torch.where(released_k > p.gate, self._residual_at(self._k, y_now),
                                         torch.zeros_like(s))
        self._exit_var = self._exit_var + (cfg.meas_noise * s) ** 2
        # predict to tick k+1
        self._tx = self._tx @ self._tf.T
        self._tx[:, nc] = 1.0
        self._tp = self._tf @ self._tp @ self._tf.T + self._tq

    def _features(self, cycle_pos: float) -> tuple[torch.Tensor, torch.Tensor]:
        """cos/sin of every line at sub-step position `cycle_pos` (in sub-steps from t = 0), and
        their time derivatives: (NB, 2H) each."""
        t = (cycle_pos + 0.5) * self.config.dt_sub
        ph = self._omega * t
        c, s = torch.cos(ph), torch.sin(ph)
        return torch.cat([c, s], -1), torch.cat([-s, c], -1) * torch.cat([self._omega] * 2, -1)

    def _update_bank(self, j: int, y: torch.Tensor, y_var: torch.Tensor,
                     extracting: torch.Tensor) -> None:
        """EKF step of every hypothesis on the separatrix at the end of cycle j."""
        cfg, p, n, nh = self.config, self.params, self._n, self._nh
        m = cfg.substeps
        phi, _ = self._features(j * m + m - 1)                        # (NB, 2H)
        e_lo, e_hi = math.exp(-cfg.c0) * 0.999, 1.0 - 1e-9
        big_e = (self._x[..., n - 1] + y[:, None]).clamp(e_lo, e_hi)  # (B, NB)
        x = torch.sqrt(-torch.log(big_e) / cfg.c0).clamp(min=1e-3)
        dx = -1.0 / (2.0 * cfg.c0 * big_e * x)
        span = cfg.i_span
        pred = (torch.einsum("bkn,kn->bk", self._x[..., : 2 * nh], phi) + self._x[..., 2 * nh]
                + span * (x + self._i_f_end[:, None] - 1.0))          # h: <= 0 always, = 0 extracting
        hvec = torch.cat([phi.expand(y.shape[0], -1, -1), torch.ones_like(x)[..., None],
                          (span * dx)[..., None]], -1)                 # (B, NB, n)
        ph = torch.einsum("bkij,bkj->bki", self._p, hvec)
        r = p.noise_scale * (span * dx) ** 2 * y_var[:, None] + p.noise_floor ** 2
        var = torch.einsum("bki,bki->bk", ph, hvec) + r
        sd = torch.sqrt(var)
        # equality: observe h = 0; censored: observe h <= 0 (truncated-Gaussian moments)
        beta = -pred / sd
        log_cdf = torch.special.log_ndtr(beta)
        lam = torch.exp(-0.5 * beta * beta - _LOG_SQRT_2PI - log_cdf)
        eq = extracting[:, None]
        shift = torch.where(eq, -pred, -sd * lam)                      # E[h | data] - pred
        keep = torch.where(eq, torch.zeros_like(var), 1.0 - lam * (lam + beta))  # Var ratio
        loglik = torch.where(eq, -0.5 * beta * beta - torch.log(sd) - _LOG_SQRT_2PI, log_cdf)
        self._x = self._x + ph * (shift / var)[..., None]
        # P -= (1 - keep) / var * ph ph^T, in place: the outer product of ph with itself is exactly
        # symmetric, so P stays symmetric without a correction (and one temporary, not five)
        outer = ph[..., :, None] * ph[..., None, :]
        self._p.sub_(outer.mul_(((1.0 - keep) / var)[..., None, None]))
        self._p.diagonal(dim1=-2, dim2=-1).add_(self._q)
        self._loglik = p.forget * self._loglik + loglik

    def _residual_at(self, j: int, y: torch.Tensor) -> torch.Tensor:
        """Measured minus predicted disturbance (A) at the end of cycle j, if it is extracting."""
        cfg, n, nh = self.config, self._n, self._nh
        phi, _ = self._features(j * cfg.substeps + cfg.substeps - 1)
        big_e = (self._x[..., n - 1] + y[:, None]).clamp(math.exp(-cfg.c0) * 0.999, 1.0 - 1e-9)
        x = torch.sqrt(-torch.log(big_e) / cfg.c0)
        measured = cfg.i_span * (1.0 - x - self._act.i_f[0][:, None])
        predicted = torch.einsum("bkn,kn->bk", self._x[..., : 2 * nh], phi) + self._x[..., 2 * nh]
        return (torch.softmax(self._loglik, dim=1) * (measured - predicted)).sum(1)

    def _predict_action(self) -> torch.Tensor:
        """The oracle's correction on the predicted ripple, mid-cycle where the action acts."""
        cfg, p, nh = self.config, self.params, self._nh
        m = cfg.substeps
        pos = (self._k + cfg.latency) * m + (m - 1) / 2.0
        phi, dphi = self._features(pos)
        coef = self._x[..., : 2 * nh]
        current = torch.einsum("bkn,kn->bk", coef, phi) + p.bias_gain * self._x[..., 2 * nh]
        slope = torch.einsum("bkn,kn->bk", coef, dphi)
        act = -(current + cfg.tau_screen * slope)
        w = torch.softmax(self._loglik, dim=1)
        return (w * act).sum(1) - p.nowcast * self._residual
