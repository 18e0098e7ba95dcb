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
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
import torch
from torch import nn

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

    bank: int = 9  #: mains-frequency hypotheses (odd: the nominal is one of them)
    bank_span: float = 0.012  #: the outermost hypotheses, relative to the nominal frequency
    release_std: float = 0.195  #: prior std of one cycle's release, R_nom units
    gate: float = 0.0108  #: release (R_nom) above which a cycle counts as extracting
    noise_scale: float = 8.0  #: inflation of the released-beam variance (its errors are coloured)
    noise_floor: float = 0.1  #: current-domain measurement noise floor, A
    drift: float = 0.0036  #: random walk of a harmonic coefficient per tick, x its prior std
    bias_std: float = 0.072  #: prior std of the slow disturbance (bias), A
    bias_drift: float = 0.000864  #: its random walk per tick, A
    e0_mean: float = 0.0488  #: prior of the beam fraction outside the separatrix at the start
    e0_std: float = 0.0100
    forget: float = 1.0  #: per-tick forgetting of the hypotheses' log-likelihoods
    bias_gain: float = 0.5  #: share of the estimated bias the action cancels
    nowcast: float = 0.336  #: share of the newest (lag-0) residual current the action cancels
    #: share of the predicted ripple's correction the action applies: below 1 shrinks it toward
    #: zero, which costs less where the estimate is wrong (an overcorrection opens gaps, whose
    #: censored measurements then teach the filter less); 1 is the oracle's law
    action_gain: float = 1.0

    def __post_init__(self) -> None:
        def need(ok: bool, what: str) -> None:
            if not ok:
                raise ValueError(f"ObserverParams.{what}")

        for f in fields(self):
            v = getattr(self, f.name)
            need(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v),
                f"{f.name} must be a finite number, got {v!r}",
            )
        need(isinstance(self.bank, int) and 1 <= self.bank <= 64, f"bank must be in [1, 64], got {self.bank}")
        need(0.0 <= self.bank_span < 0.2, f"bank_span must be in [0, 0.2), got {self.bank_span}")
        need(self.release_std > 0, "release_std must be > 0")
        need(self.noise_scale > 0 and self.noise_floor > 0, "noise_scale and noise_floor must be > 0")
        need(
            min(self.drift, self.bias_std, self.bias_drift, self.gate) >= 0,
            "drift, bias_std, bias_drift and gate must be >= 0",
        )
        need(0.0 < self.e0_mean < 1.0 and self.e0_std > 0, "e0_mean must be in (0, 1), e0_std > 0")
        need(0.0 < self.forget <= 1.0, f"forget must be in (0, 1], got {self.forget}")
        need(0.0 < self.action_gain <= 2.0, f"action_gain must be in (0, 2], got {self.action_gain}")

    def replace(self, **changes: Any) -> ObserverParams:
        return ObserverParams(**{**asdict(self), **changes})


def _as_tuple(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


@dataclass(frozen=True)
class ObserverHypotheses:
    """What the observer does not know exactly about the machine, as sets of hypotheses.

    Each set is relative to the SpillConfig the observer is built for (offsets of the latency,
    factors on the others); a set of one nominal value is "known exactly". The default, all
    singletons, is the fixed observer. Every combination is a machine hypothesis: a SpillConfig
    with those fields changed, whose commanded current is replayed through the model's own
    actuator (`SpillModel.actuate`) and whose transit is inverted with the model's own
    `transit_cycle_system`; each carries a full mains bank, so the bank's hypothesis axis becomes
    (machine x mains frequency) and the harmonic regression's likelihood mixes them all. Each
    hypothesis predicts for its own latency and screening.

    `line` adds the hypothesis of one ripple line the config does not model, at an unknown
    frequency: one fixed observer (nominal machine, `line_bank` mains hypotheses) per candidate
    frequency, with that line in its regression at `line_scale` x the ripple law's prior. They
    are mixed with the observer without the line by their marginal likelihoods (scaled by
    `line_temper`), with prior `line_prior` spread evenly over the candidates. A grid as fine as a
    spill resolves (every 20 Hz over 43 ms) suffices: a line 10 Hz from its candidate is tracked
    by the coefficients' random walk (bench/results/observer.md).
    """

    latency: tuple[int, ...] = (0,)  #: offsets from config.latency (cycles)
    f_screen: tuple[float, ...] = (1.0,)  #: factors on config.f_screen
    slow_fraction: tuple[float, ...] = (1.0,)  #: factors on config.slow_fraction
    slow_mean: tuple[float, ...] = (1.0,)  #: factors on config.slow_mean
    machine_temper: float = 1.0  #: scale of the machine hypotheses' log-likelihoods
    #: candidate frequencies (Hz) of one ripple line the config does not model (see the class doc)
    line: tuple[float, ...] = ()
    line_prior: float = 0.5  #: prior probability that the machine has such a line
    line_scale: float = 0.3  #: prior std of its coefficients, x the ripple law's at its frequency
    line_temper: float = 0.1  #: scale of the log-likelihoods that weigh the line hypotheses
    line_bank: int = 3  #: mains-frequency hypotheses of each line hypothesis's observer

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _as_tuple(getattr(self, f.name)))

        def need(ok: bool, what: str) -> None:
            if not ok:
                raise ValueError(f"ObserverHypotheses.{what}")

        def number(v: Any) -> bool:
            return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

        for name in ("machine_temper", "line_temper"):
            t = getattr(self, name)
            need(number(t) and 0.0 <= t <= 10.0, f"{name} must be in [0, 10], got {t!r}")
        need(
            number(self.line_prior) and 0.0 < self.line_prior < 1.0,
            f"line_prior must be in (0, 1), got {self.line_prior!r}",
        )
        need(
            number(self.line_scale) and 0.0 < self.line_scale <= 10.0,
            f"line_scale must be in (0, 10], got {self.line_scale!r}",
        )
        need(
            isinstance(self.line_bank, int)
            and not isinstance(self.line_bank, bool)
            and 1 <= self.line_bank <= 64,
            f"line_bank must be an integer in [1, 64], got {self.line_bank!r}",
        )
        need(
            isinstance(self.line, tuple)
            and len(self.line) <= 64
            and len(set(self.line)) == len(self.line)
            and all(number(f) and f > 0.0 for f in self.line),
            f"line must be at most 64 distinct frequencies > 0 Hz, got {self.line!r}",
        )

        need(
            isinstance(self.latency, tuple)
            and 1 <= len(self.latency) <= 8
            and all(isinstance(v, int) and not isinstance(v, bool) and -8 <= v <= 8 for v in self.latency)
            and len(set(self.latency)) == len(self.latency),
            f"latency must be 1 to 8 distinct integer offsets in [-8, 8], got {self.latency!r}",
        )
        for name in ("f_screen", "slow_fraction", "slow_mean"):
            v = getattr(self, name)
            need(
                isinstance(v, tuple)
                and 1 <= len(v) <= 16
                and len(set(v)) == len(v)
                and all(
                    isinstance(x, (int, float))
                    and not isinstance(x, bool)
                    and math.isfinite(x)
                    and 0.0 < x <= 10.0
                    for x in v
                ),
                f"{name} must be 1 to 16 distinct factors in (0, 10], got {v!r}",
            )
        need(self.count <= 64, f"at most 64 machine hypotheses, got {self.count}")

    @property
    def count(self) -> int:
        return len(self.latency) * len(self.f_screen) * len(self.slow_fraction) * len(self.slow_mean)

    @property
    def fixed(self) -> bool:
        """True if every set holds only the nominal value and no line is a candidate (the fixed
        observer)."""
        return (
            self.latency == (0,)
            and self.f_screen == (1.0,)
            and self.slow_fraction == (1.0,)
            and self.slow_mean == (1.0,)
            and not self.line
        )

    def machine_configs(self, cfg: SpillConfig) -> list[SpillConfig]:
        """One SpillConfig per machine hypothesis (latency-major); the nominal one is cfg itself."""
        out = []
        for dl in self.latency:
            for fs in self.f_screen:
                for fr in self.slow_fraction:
                    for mt in self.slow_mean:
                        if (dl, fs, fr, mt) == (0, 1.0, 1.0, 1.0):
                            out.append(cfg)
                            continue
                        out.append(
                            replace(
                                cfg,
                                latency=cfg.latency + dl,
                                f_screen=cfg.f_screen * fs,
                                slow_fraction=min(1.0, cfg.slow_fraction * fr),
                                slow_mean=cfg.slow_mean * mt,
                            )
                        )
        return out

    def replace(self, **changes: Any) -> ObserverHypotheses:
        return ObserverHypotheses(**{**asdict(self), **changes})


#: a candidate line closer than this to a modelled harmonic is indistinguishable from it
LINE_SEPARATION_HZ = 1.0


def line_grid(cfg: SpillConfig, lo: float, hi: float, step: float) -> tuple[float, ...]:
    """Candidate frequencies of an unmodelled line: every `step` Hz from `lo` to `hi`, skipping
    those within LINE_SEPARATION_HZ of cfg's harmonics (ObserverHypotheses.line)."""
    grid = [lo + i * step for i in range(int((hi - lo) / step + 1e-9) + 1)]
    return tuple(round(f, 6) for f in grid if all(abs(f - h) >= LINE_SEPARATION_HZ for h in cfg.harmonics))


def ripple_prior_std(cfg: SpillConfig, freqs: tuple[float, ...] | None = None) -> np.ndarray:
    """Prior std (A) of each cos and sin coefficient of the ripple lines (cfg.harmonics, or the
    lines at `freqs`), from the ripple law."""
    f = np.asarray(cfg.harmonics if freqs is None else freqs, dtype=np.float64)
    base = cfg.ripple_amp * (f / cfg.ripple_ref_freq) ** cfg.ripple_exponent
    spread2 = cfg.harmonic_spread**2 / 3.0  # E[U(0, s)^2]
    lo, hi = cfg.spill_factor_lo, cfg.spill_factor_hi
    factor2 = (lo * lo + lo * hi + hi * hi) / 3.0  # E[U(lo, hi)^2]
    return np.sqrt(base * base * spread2 * factor2 / 2.0)  # A sin + B cos: E[A^2] / 2 each


def transit_filter(cfg: SpillConfig) -> tuple[np.ndarray, np.ndarray]:
    """The transit filter's cycle map f and observation vector h (float64), from the model's own
    `transit_cycle_system`: state [compartments (R_nom units) at a cycle's start, r_k, r_{k-1}]."""
    a, b, h, d = transit_cycle_system(cfg)
    nc = a.shape[0]
    f = np.zeros((nc + 2, nc + 2))
    f[:nc, :nc], f[:nc, nc] = a, b
    f[nc + 1, nc] = 1.0  # r_k becomes r_{k-1}
    return f, np.concatenate([h, [float(d)], [0.0]]) * cfg.r_nom


def bank_scale(params: ObserverParams) -> np.ndarray:
    """The relative mains-frequency offset of every hypothesis of the bank, (bank,) float64."""
    p = params
    scale = (
        torch.linspace(-p.bank_span, p.bank_span, p.bank, dtype=torch.float64)
        if p.bank > 1
        else torch.zeros(1)
    )
    return scale.double().numpy()


def lines_prior_std(cfg: SpillConfig) -> np.ndarray:
    """Prior std (A) of each cos and sin coefficient of every line of the machine (cfg.lines):
    the ripple law's for the harmonics, each extra line's from its amplitude and the per-spill
    factor."""
    lo, hi = cfg.spill_factor_lo, cfg.spill_factor_hi
    factor2 = (lo * lo + lo * hi + hi * hi) / 3.0  # E[U(lo, hi)^2]
    extra = np.asarray(cfg.extra_amps, dtype=np.float64) * math.sqrt(factor2 / 2.0)
    return np.concatenate([ripple_prior_std(cfg), extra])


def priors(
    cfg: SpillConfig, params: ObserverParams, line: tuple[float, float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Prior variances and per-tick random walks of the regression's [cos, sin, bias, E_0]; with
    `line` (frequency, scale) that line follows cfg.lines at scale x the ripple law's prior."""
    p, sd = params, lines_prior_std(cfg)
    if line is not None:
        sd = np.concatenate([sd, line[1] * ripple_prior_std(cfg, (line[0],))])
    prior = np.concatenate([sd, sd, [p.bias_std, p.e0_std]])
    walk = np.concatenate([(p.drift * sd) ** 2, (p.drift * sd) ** 2, [p.bias_drift**2, 0.0]])
    return prior**2, walk


class HarmonicObserver(TorchController):
    """Model-based ripple observer and feed-forward; a controller like the PID (see module doc).

    With `hypotheses` (ObserverHypotheses) it also carries the latency, the screening cutoff and
    the slow transit channel as hypotheses mixed by likelihood (the self-calibrating observer,
    builtin:observer-adaptive); without, or with singleton sets, it is the fixed observer.
    """

    kind = "observer"

    def __init__(
        self,
        config: SpillConfig | dict[str, Any] | None = None,
        params: ObserverParams | dict[str, Any] | None = None,
        clip: float | None = None,
        hypotheses: ObserverHypotheses | dict[str, Any] | None = None,
    ) -> None:
        super().__init__(clip)
        if isinstance(config, dict):
            config = SpillConfig(**config)
        if isinstance(params, dict):
            params = ObserverParams(**params)
        if isinstance(hypotheses, dict):
            hypotheses = ObserverHypotheses(**hypotheses)
        self.config = config or SpillConfig()
        self.params = params or ObserverParams()
        self.hypotheses = hypotheses or ObserverHypotheses()
        # every hypothesis must be a valid machine (a latency offset below 1 cycle is refused here)
        self._machine_cfgs = self.hypotheses.machine_configs(self.config)
        # the distinct actuators (latency, screening) and transits (slow channel) among them
        act_keys = [(c.latency, c.f_screen) for c in self._machine_cfgs]
        tr_keys = [(c.slow_fraction, c.slow_mean) for c in self._machine_cfgs]
        self._act_keys, self._tr_keys = list(dict.fromkeys(act_keys)), list(dict.fromkeys(tr_keys))
        self._act_index = [self._act_keys.index(k) for k in act_keys]
        self._tr_index = [self._tr_keys.index(k) for k in tr_keys]
        self._actuator_cfgs = [self._machine_cfgs[act_keys.index(k)] for k in self._act_keys]
        self._transit_cfgs = [self._machine_cfgs[tr_keys.index(k)] for k in self._tr_keys]
        sizes = {transit_cycle_system(c)[0].shape[0] for c in self._transit_cfgs}
        if len(sizes) != 1:
            raise ValueError(
                "ObserverHypotheses.slow_fraction: every transit hypothesis must have "
                "the same channels (a slow share of 0 removes one)"
            )
        #: refuse spills drawn for another SpillConfig (the robustness study turns this off)
        self.strict = True
        #: (frequency, prior scale) of the candidate line this observer adds to its regression,
        #: set on the line hypotheses' observers only
        self._line: tuple[float, float] | None = None
        self._members = self._line_hypotheses()  # typed view of the registered line_observers
        self.line_observers = nn.ModuleList(self._members)

    def _line_hypotheses(self) -> list[HarmonicObserver]:
        """One fixed observer per candidate line frequency (`ObserverHypotheses.line`)."""
        h, cfg = self.hypotheses, self.config
        out = []
        for f in h.line:
            if any(abs(f - g) < LINE_SEPARATION_HZ for g in cfg.harmonics) or f >= 0.5 / cfg.dt_sub:
                raise ValueError(
                    f"ObserverHypotheses.line: {f:g} Hz is within {LINE_SEPARATION_HZ:g} Hz of a "
                    f"modelled harmonic or "
                    f"above the sub-step Nyquist frequency ({0.5 / cfg.dt_sub:g} Hz)"
                )
            member = HarmonicObserver(cfg, self.params.replace(bank=h.line_bank), self.clip)
            member._line = (float(f), h.line_scale)
            out.append(member)
        return out

    # --- model.pt ------------------------------------------------------------------------------
    def hyperparameters(self) -> dict[str, Any]:
        cfg = {k: list(v) if isinstance(v, tuple) else v for k, v in self.config.to_dict().items()}
        out: dict[str, Any] = {"config": cfg, "params": asdict(self.params)}
        if not self.hypotheses.fixed:  # a fixed observer's model.pt is unchanged
            out["hypotheses"] = {
                k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self.hypotheses).items()
            }
        return out

    def parameter_count(self) -> int:
        return len(fields(ObserverParams))

    @property
    def line_posterior(self) -> torch.Tensor | None:
        """Posterior probability of each candidate line (B, F) after the latest tick; None
        without line hypotheses or before a spill."""
        weights = self.__dict__.get("_line_weights")
        return None if weights is None or not self.line_observers else weights[:, 1:]

    def summary(self) -> str:
        p, h = self.params, self.hypotheses
        text = (
            f"OBSERVER({p.bank} mains hypotheses +-{100 * p.bank_span:g} %, "
            f"{len(self.config.harmonics)} harmonics"
            + (f" + {len(self.config.extra_lines)} extra lines" if self.config.extra_lines else "")
            + f", latency {self.config.latency}"
        )
        if not h.fixed:
            lat = "/".join(str(self.config.latency + d) for d in h.latency)
            text += (
                f"; self-calibrating: {h.count} machine hypotheses, latency {lat} x "
                f"{len(h.f_screen)} screening cutoffs x {len(h.slow_fraction)} slow shares x "
                f"{len(h.slow_mean)} slow times"
            )
            if h.line:
                text += (
                    f"; one unmodelled line at {len(h.line)} candidate frequencies "
                    f"{min(h.line):g}-{max(h.line):g} Hz"
                )
        return text + f"): {self.parameter_count()} constants"

    # --- the loop ------------------------------------------------------------------------------
    def reset(self, spills: Any) -> None:
        self.check_spills(spills)
        self._out_dtype = getattr(spills, "dtype", torch.float32)
        self.reset_state(int(spills.size), torch.device(getattr(spills, "device", "cpu")), torch.float64)

    def check_spills(self, spills: Any) -> None:
        """Refuse spills drawn for another SpillConfig than the observer's (unless not `strict`)."""
        theirs = getattr(spills, "config", self.config)
        if self.strict and theirs != self.config:
            differ = [f for f in SpillConfig.field_names() if getattr(theirs, f) != getattr(self.config, f)]
            raise ConfigMismatchError(
                f"the spills were drawn for another SpillConfig than the observer was built for "
                f"({', '.join(differ)} differ); build it for that config, or set strict = False to "
                f"study the mismatch"
            )

    def reset_state(self, batch: int, device: torch.device, dtype: torch.dtype) -> None:
        cfg, p = self.config, self.params
        dtype = torch.float64
        self._out_dtype = getattr(self, "_out_dtype", torch.float32)
        opts: dict[str, Any] = {"device": device, "dtype": dtype}
        self._k = 0
        # actuator hypotheses (g): one replay of the commanded current each, through the model
        self._plants = [SpillModel(c, device=device, dtype=dtype) for c in self._actuator_cfgs]
        self._acts = [plant.initial_actuator(batch) for plant in self._plants]
        nominal = (
            self._act_keys.index((cfg.latency, cfg.f_screen))
            if ((cfg.latency, cfg.f_screen) in self._act_keys)
            else 0
        )
        self._plant, self._act = self._plants[nominal], self._acts[nominal]
        ng = len(self._machine_cfgs)  # machine hypotheses
        self._ng = ng
        self._act_ix = torch.as_tensor(self._act_index, device=device)
        self._tr_ix = torch.as_tensor(self._tr_index, device=device)
        self._i_f_end = torch.zeros(batch, ng, **opts)  # I_f / I_span, end of cycle k-1
        # transit filters (t): state [compartments (R_nom units) at the start of cycle k, r_k, r_{k-1}]
        fs, ths = zip(*(transit_filter(c) for c in self._transit_cfgs), strict=True)
        self._nc = nc = fs[0].shape[0] - 2
        self._nt = nt = len(fs)
        self._tq = torch.zeros(nc + 2, nc + 2, **opts)
        self._tq[nc, nc] = p.release_std**2
        if nt == 1:  # the fixed observer's filter, shapes (B, n) as always
            self._tf = torch.as_tensor(fs[0], **opts)
            self._th = torch.as_tensor(ths[0], **opts)
            self._tx = torch.zeros(batch, nc + 2, **opts)
            self._tx[:, nc] = 1.0
            self._tp = self._tq.expand(batch, nc + 2, nc + 2).clone()
        else:  # one filter per transit hypothesis, (B, NT, n)
            self._tf = torch.as_tensor(np.stack(fs), **opts)
            self._th = torch.as_tensor(np.stack(ths), **opts)
            self._tx = torch.zeros(batch, nt, nc + 2, **opts)
            self._tx[..., nc] = 1.0
            self._tp = self._tq.expand(batch, nt, nc + 2, nc + 2).clone()
        self._exits = torch.zeros(batch, **opts)  # sum of s so far (R_nom units)
        self._exit_var = torch.zeros(batch, **opts)
        # harmonic regression bank: state [cos (H), sin (H), bias, E_0] per hypothesis
        # (actuator-major, then mains frequency)
        lines = cfg.lines if self._line is None else (*cfg.lines, self._line[0])
        nh = len(lines)
        freqs = torch.as_tensor(lines, **opts)
        scale = torch.as_tensor(bank_scale(p), **opts)
        omega = 2.0 * math.pi * (1.0 + scale)[:, None] * freqs[None, :]  # (NB, H) rad/s
        self._omega = omega if ng == 1 else omega.repeat(ng, 1)  # (NG*NB, H)
        nk = ng * p.bank
        self._latency_k = [c.latency for c in self._machine_cfgs for _ in range(p.bank)]
        self._tau_k = torch.as_tensor(
            [c.tau_screen for c in self._machine_cfgs for _ in range(p.bank)], **opts
        )
        n = 2 * nh + 2
        self._n, self._nh = n, nh
        prior_var, walk = priors(cfg, p, self._line)
        self._q = torch.as_tensor(walk, **opts)
        self._x = torch.zeros(batch, nk, n, **opts)
        self._x[..., n - 1] = p.e0_mean
        self._p = torch.diag(torch.as_tensor(prior_var, **opts)).expand(batch, nk, n, n).clone()
        self._loglik = torch.zeros(batch, nk, **opts)
        self._residual = torch.zeros(batch, **opts)
        for member in self._members:
            member.reset_state(batch, device, dtype)
        if self.line_observers:
            h, nf = self.hypotheses, len(self.line_observers)
            prior = [math.log(1.0 - h.line_prior)] + [math.log(h.line_prior / nf)] * nf
            self._line_log_prior = torch.as_tensor(prior, **opts)
            self._line_weights = torch.softmax(self._line_log_prior, 0).expand(batch, -1)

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
        s = s.detach().to(torch.float64)
        self._observe(s)
        action = self._predict_action()
        if not self.line_observers:
            return action
        # the line hypotheses: each observer's marginal likelihood (its bank's mean likelihood)
        actions = torch.stack([action, *(m.propose(s) for m in self._members)], 1)
        ll = torch.stack(
            [torch.logsumexp(o._loglik, 1) - math.log(o._loglik.shape[1]) for o in (self, *self._members)], 1
        )
        self._line_weights = torch.softmax(self.hypotheses.line_temper * ll + self._line_log_prior, 1)
        return (self._line_weights * actions).sum(1)

    @torch.no_grad()
    def commit(self, applied: torch.Tensor) -> None:
        """Replay the commanded-current path of the cycle to come with the action applied."""
        for member in self._members:
            member.commit(applied)
        a = limit_action(applied.detach().to(torch.float64), self.clip)
        self._i_f_end = self._screened()  # end of cycle k
        if self._act.cycle < self.config.cycles:
            for plant, act in zip(self._plants, self._acts, strict=True):
                plant.actuate(act, a)
                act.cycle += 1
        self._k += 1

    # --- the parts ---------------------------------------------------------------------------

    def _per_hypothesis(self, v: torch.Tensor) -> torch.Tensor:
        """(B, NG) per machine hypothesis -> (B, NK) per bank hypothesis."""
        return v if self._ng == 1 else v.repeat_interleave(self.params.bank, dim=1)

    def _screened(self) -> torch.Tensor:
        """I_f / I_span now, per machine hypothesis, (B, NG)."""
        i_f = torch.stack([act.i_f[0] for act in self._acts], 1)
        return i_f if len(self._acts) == self._ng else i_f[:, self._act_ix]

    def _observe(self, s: torch.Tensor) -> None:
        """Tick k: the transit filter takes s_k; the bank takes cycle k-1's separatrix (lag 1)."""
        cfg, p, nc = self.config, self.params, self._nc
        if self._k == 0:
            for plant, act in zip(self._plants, self._acts, strict=True):
                plant.actuate(act, torch.zeros_like(s))  # cycle 0 runs on no action
                act.cycle = 1
        if self._nt == 1:
            released_k, released_prev, transit, transit_var, comp_end = self._transit_one(s)
        else:  # (B, NT) -> (B, NG): per machine hypothesis
            r_k, r_prev, tr, tr_var, comp = self._transit_each(s)
            ix = self._tr_ix
            released_k, released_prev, transit, transit_var = (
                r_k[:, ix],
                r_prev[:, ix],
                tr[:, ix],
                tr_var[:, ix],
            )
            comp_end = None if comp is None else comp[:, ix]
        exits, exit_var = (
            (self._exits, self._exit_var)
            if transit.dim() == 1
            else (self._exits[:, None], self._exit_var[:, None])
        )
        if self._k > 0:
            y = (exits + transit) * cfg.r_nom  # released by the end of k-1
            y_var = (exit_var + transit_var) * cfg.r_nom**2
            extracting = (released_prev > p.gate) & (released_k > p.gate)
            self._update_bank(self._k - 1, y, y_var, extracting)
        self._exits = self._exits + s
        if p.nowcast > 0.0:
            assert comp_end is not None  # the transit filters compute it whenever the nowcast is on
            if self._ng == 1:
                y_now = (self._exits + comp_end) * cfg.r_nom
                self._residual = torch.where(
                    released_k > p.gate, self._residual_at(self._k, y_now), torch.zeros_like(s)
                )
            else:
                exits_now = self._exits if comp_end.dim() == 1 else self._exits[:, None]
                y_now = (exits_now + comp_end) * cfg.r_nom
                now = released_k > p.gate
                now = now[:, None] if now.dim() == 1 else self._per_hypothesis(now)
                self._residual = self._residual_at(self._k, y_now, now)
        self._exit_var = self._exit_var + (cfg.meas_noise * s) ** 2
        # predict to tick k+1
        if self._nt == 1:
            self._tx = self._tx @ self._tf.T
            self._tx[:, nc] = 1.0
            self._tp = self._tf @ self._tp @ self._tf.T + self._tq
        else:
            self._tx = torch.einsum("tij,btj->bti", self._tf, self._tx)
            self._tx[..., nc] = 1.0
            self._tp = self._tf @ self._tp @ self._tf.transpose(-1, -2) + self._tq

    def _transit_one(
        self, s: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """The fixed observer's transit filter update with y_k = s_k."""
        cfg, nc = self.config, self._nc
        ph = torch.einsum("bij,j->bi", self._tp, self._th)
        var_y = torch.einsum("bi,i->b", ph, self._th) + (cfg.meas_noise * s.clamp(min=0.05)) ** 2 + 1e-6
        gain = ph / var_y[:, None]
        self._tx = self._tx + gain * (s - self._tx @ self._th)[:, None]
        self._tp = self._tp - gain[:, :, None] * ph[:, None, :]
        comp_end = None
        if self.params.nowcast > 0.0:
            comp_end = (
                self._tx[:, :nc] @ self._tf[:nc, :nc].T + self._tx[:, nc : nc + 1] * self._tf[:nc, nc]
            ).sum(1)
        return (
            self._tx[:, nc],
            self._tx[:, nc + 1],
            self._tx[:, :nc].sum(1),  # transit: end of k-1
            self._tp[:, :nc, :nc].sum((1, 2)),
            comp_end,
        )

    def _transit_each(
        self, s: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """Every transit hypothesis's filter takes s_k: its estimates, (B, NT) each."""
        cfg, nc = self.config, self._nc
        ph = torch.einsum("btij,tj->bti", self._tp, self._th)
        var_y = (
            torch.einsum("bti,ti->bt", ph, self._th)
            + ((cfg.meas_noise * s.clamp(min=0.05)) ** 2 + 1e-6)[:, None]
        )
        innov = s[:, None] - torch.einsum("bti,ti->bt", self._tx, self._th)
        gain = ph / var_y[..., None]
        self._tx = self._tx + gain * innov[..., None]
        self._tp = self._tp - gain[..., :, None] * ph[..., None, :]
        comp_end = None
        if self.params.nowcast > 0.0:
            comp_end = (
                torch.einsum("tij,btj->bti", self._tf[:, :nc, :nc], self._tx[..., :nc])
                + self._tx[..., nc : nc + 1] * self._tf[:, :nc, nc]
            ).sum(2)
        return (
            self._tx[..., nc],
            self._tx[..., nc + 1],
            self._tx[..., :nc].sum(2),
            self._tp[..., :nc, :nc].sum((2, 3)),
            comp_end,
        )

    def _features(self, cycle_pos: float | torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """cos/sin of every line at sub-step position `cycle_pos` (in sub-steps from t = 0; a
        number, or one per bank hypothesis, (NK,)), and their time derivatives: (NK, 2H) each."""
        t = (cycle_pos + 0.5) * self.config.dt_sub
        ph = self._omega * (t if isinstance(t, float) else t[:, None])
        c, s = torch.cos(ph), torch.sin(ph)
        return torch.cat([c, s], -1), torch.cat([-s, c], -1) * torch.cat([self._omega] * 2, -1)

    def _update_bank(self, j: int, y: torch.Tensor, y_var: torch.Tensor, extracting: torch.Tensor) -> None:
        """EKF step of every hypothesis on the separatrix at the end of cycle j."""
        cfg, p, n, nh = self.config, self.params, self._n, self._nh
        m = cfg.substeps
        phi, _ = self._features(float(j * m + m - 1))  # (NK, 2H)
        e_lo, e_hi = math.exp(-cfg.c0) * 0.999, 1.0 - 1e-9
        y, y_var = (
            (y[:, None], y_var[:, None])
            if y.dim() == 1
            else (self._per_hypothesis(y), self._per_hypothesis(y_var))
        )
        big_e = (self._x[..., n - 1] + y).clamp(e_lo, e_hi)  # (B, NK)
        x = torch.sqrt(-torch.log(big_e) / cfg.c0).clamp(min=1e-3)
        dx = -1.0 / (2.0 * cfg.c0 * big_e * x)
        span = cfg.i_span
        pred = (
            torch.einsum("bkn,kn->bk", self._x[..., : 2 * nh], phi)
            + self._x[..., 2 * nh]
            + span * (x + self._per_hypothesis(self._i_f_end) - 1.0)
        )  # <= 0, = 0 extracting
        hvec = torch.cat(
            [phi.expand(y.shape[0], -1, -1), torch.ones_like(x)[..., None], (span * dx)[..., None]], -1
        )  # (B, NK, n)
        ph = torch.einsum("bkij,bkj->bki", self._p, hvec)
        r = p.noise_scale * (span * dx) ** 2 * y_var + p.noise_floor**2
        var = torch.einsum("bki,bki->bk", ph, hvec) + r
        sd = torch.sqrt(var)
        # equality: observe h = 0; censored: observe h <= 0 (truncated-Gaussian moments)
        beta = -pred / sd
        log_cdf = torch.special.log_ndtr(beta)
        lam = torch.exp(-0.5 * beta * beta - _LOG_SQRT_2PI - log_cdf)
        eq = extracting[:, None] if extracting.dim() == 1 else self._per_hypothesis(extracting)
        shift = torch.where(eq, -pred, -sd * lam)  # E[h | data] - pred
        keep = torch.where(eq, torch.zeros_like(var), 1.0 - lam * (lam + beta))  # Var ratio
        loglik = torch.where(eq, -0.5 * beta * beta - torch.log(sd) - _LOG_SQRT_2PI, log_cdf)
        self._x = self._x + ph * (shift / var)[..., None]
        # P -= (1 - keep) / var * ph ph^T, in place: the outer product of ph with itself is exactly
        # symmetric, so P stays symmetric without a correction (and one temporary, not five)
        outer = ph[..., :, None] * ph[..., None, :]
        self._p.sub_(outer.mul_(((1.0 - keep) / var)[..., None, None]))
        self._p.diagonal(dim1=-2, dim2=-1).add_(self._q)
        self._loglik = p.forget * self._loglik + loglik

    def _residual_at(self, j: int, y: torch.Tensor, gate: torch.Tensor | None = None) -> torch.Tensor:
        """Measured minus predicted disturbance (A) at the end of cycle j (mixed over the bank;
        per machine hypothesis, y (B, NG), only where its `gate` (B, NK) says it is extracting)."""
        cfg, n, nh = self.config, self._n, self._nh
        phi, _ = self._features(float(j * cfg.substeps + cfg.substeps - 1))
        y = y[:, None] if y.dim() == 1 else self._per_hypothesis(y)
        big_e = (self._x[..., n - 1] + y).clamp(math.exp(-cfg.c0) * 0.999, 1.0 - 1e-9)
        x = torch.sqrt(-torch.log(big_e) / cfg.c0)
        measured = cfg.i_span * (1.0 - x - self._per_hypothesis(self._screened()))
        predicted = torch.einsum("bkn,kn->bk", self._x[..., : 2 * nh], phi) + self._x[..., 2 * nh]
        residual = measured - predicted
        if gate is not None:
            residual = torch.where(gate, residual, torch.zeros_like(residual))
        return (self._weights() * residual).sum(1)

    def _weights(self) -> torch.Tensor:
        """Posterior weight of every bank hypothesis, (B, NK): the likelihood's, with the machine
        hypotheses' marginal log-likelihoods scaled by `machine_temper`."""
        temper = self.hypotheses.machine_temper
        if self._ng == 1 or temper == 1.0:
            return torch.softmax(self._loglik, dim=1)
        ll = self._loglik.reshape(self._loglik.shape[0], self._ng, -1)
        machine = torch.softmax(temper * torch.logsumexp(ll, 2), dim=1)
        return (torch.softmax(ll, 2) * machine[..., None]).reshape(self._loglik.shape)

    def _predict_action(self) -> torch.Tensor:
        """The oracle's correction on the predicted ripple, mid-cycle where the action acts (for
        each hypothesis at its own latency and screening)."""
        cfg, p, nh = self.config, self.params, self._nh
        m = cfg.substeps
        if self._ng == 1:  # the fixed observer: its machine is cfg itself
            machine = self._machine_cfgs[0]
            pos: float | torch.Tensor = (self._k + machine.latency) * m + (m - 1) / 2.0
            tau: float | torch.Tensor = machine.tau_screen
        else:
            pos = torch.as_tensor(
                [(self._k + lat) * m + (m - 1) / 2.0 for lat in self._latency_k],
                dtype=self._omega.dtype,
                device=self._omega.device,
            )
            tau = self._tau_k
        phi, dphi = self._features(pos)
        coef = self._x[..., : 2 * nh]
        current = torch.einsum("bkn,kn->bk", coef, phi) + p.bias_gain * self._x[..., 2 * nh]
        slope = torch.einsum("bkn,kn->bk", coef, dphi)
        act = -(current + tau * slope)
        w = self._weights()
        return p.action_gain * (w * act).sum(1) - p.nowcast * self._residual


def lift_strict(controller: TorchController) -> TorchController:
    """Let every observer inside `controller` run on spills of another SpillConfig than its own
    (a robustness study, or training over randomised machines); returns the controller."""
    for module in controller.modules():
        if isinstance(module, HarmonicObserver):
            module.strict = False
    return controller


def assumed_machine(controller: TorchController) -> SpillConfig:
    """The SpillConfig a controller was built for: its observer's, or the model's nominal one."""
    for module in controller.modules():
        if isinstance(module, HarmonicObserver):
            return module.config
    return SpillConfig()


#: The ripple law's fields: an observer rebuilt for another machine keeps those of the machine its
#: constants were tuned on (`observer_machine`).
RIPPLE_LAW = (
    "ripple_amp",
    "ripple_ref_freq",
    "ripple_exponent",
    "harmonic_spread",
    "spill_factor_lo",
    "spill_factor_hi",
)


def observer_machine(cfg: SpillConfig, tuned_on: SpillConfig | None = None) -> SpillConfig:
    """The SpillConfig an observer with tuned constants is rebuilt on for the machine `cfg`: cfg
    with the ripple law of `tuned_on` (the nominal model by default). The constants (the random
    walks, the noise inflation) were tuned with that law's priors, and they do not carry over to
    another: measured on latency=3 slow_fraction=0.6 ripple_amp=1.3 with a 95 Hz line (50 spills),
    the observer built with the true ripple_amp 1.3 reached 0.723, with the nominal 1.0 0.830, with
    an overestimated 1.83 0.582 (bench/results/adaptation.md)."""
    ref = tuned_on or SpillConfig()
    return replace(cfg, **{name: getattr(ref, name) for name in RIPPLE_LAW})
