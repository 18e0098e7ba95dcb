"""Every parameter of the spill model (SPILL_MODEL.md), with its default and its validation.

[fact] values come from the public Mu2e record, [physics] from slow-extraction theory, [tuned]
values are free parameters chosen so that the defaults meet the calibration targets
(SPILL_MODEL.md section 6; see tests/test_calibration.py and bench/calibrate_pid.py).

Departures from SPILL_MODEL.md's first-guess values, all [tuned] and recorded in
bench/results/sim_calibration.md: latency 2 cycles (1 made the grid-searched PID too good,
0.73 to 0.83), ripple 1.0 A at 180 Hz with a per-spill factor U(0.4, 1.6) (the spread of the
paper's Figure 2), and a two-channel transit kernel: half of the release escapes through the
fast gamma channel (0.1 ms, shape 2), half through a slow exponential channel of 2.5 ms (slow
escape near the unstable fixed points), which fills the near-zero bins (29 % -> 6 %, reference
5.6 %) without smoothing the bursts (ripple raised to keep the open-loop SDF).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

#: Mains-harmonic ripple lines in Hz (mains and 12-pulse rectifier lines) [physics].
DEFAULT_HARMONICS: tuple[float, ...] = (
    60.0,
    120.0,
    180.0,
    240.0,
    300.0,
    360.0,
    420.0,
    480.0,
    540.0,
    600.0,
    720.0,
)


#: At most this many extra ripple lines (SpillConfig.extra_lines).
MAX_EXTRA_LINES = 8


def _check(
    name: str, value: Any, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False
) -> None:
    """Raise ValueError naming the field and its allowed range unless lo <(=) value <(=) hi."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        ok = (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
    if not ok:
        left, right = "(" if lo_open else "[", ")" if hi_open else "]"
        raise ValueError(f"SpillConfig.{name} must be in {left}{lo}, {hi}{right}, got {value!r}")


def _check_int(name: str, value: Any, lo: int, hi: int) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
        raise ValueError(f"SpillConfig.{name} must be an integer in [{lo}, {hi}], got {value!r}")


@dataclass(frozen=True)
class SpillConfig:
    """Parameters of the spill model; immutable, validated on construction."""

    # --- time grid -------------------------------------------------------------------------
    cycles: int = 430  #: control cycles per spill T [fact]
    dt: float = 1e-4  #: control period, s (10 kHz) [fact]
    substeps: int = 5  #: integration sub-steps per cycle M [tuned]
    # --- quadrupole current and tune ---------------------------------------------------------
    latency: int = 2  #: cycles from the action's computation to its effect [tuned]
    clip: float | None = None  #: action clipping c_clip in A (None: none) [fact: 3/5/10 A]
    current_max: float = 80.0  #: power-supply range [0, current_max] A [fact]
    slew: float | None = None  #: slew limit of the commanded current, A/cycle (None: none)
    f_screen: float = 2000.0  #: eddy-current screening cutoff, Hz [tuned]
    q0: float = 9.65  #: bare tune at 0 A [fact]
    q_res: float = 29.0 / 3.0  #: third-integer resonance [fact]
    i_span: float = 70.0  #: current that moves the tune from q0 to q_res, A [tuned]
    ramp_precompensate: bool = True  #: program the ramp so that the *screened* current is nominal
    # --- extraction ----------------------------------------------------------------------------
    c0: float = 3.15  #: stable action at the start, in rms emittances [physics]
    f_end: float = 0.01  #: circulating fraction at the nominal spill's end [tuned]
    transit_mean: float = 1e-4  #: mean transit time of the fast channel, s [tuned]
    transit_shape: int = 2  #: gamma shape (cascaded lags) of the fast channel [tuned]
    slow_fraction: float = 0.5  #: share of the release through the slow channel [tuned]
    slow_mean: float = 2.5e-3  #: mean transit time of the slow channel, s [tuned]
    slow_shape: int = 1  #: gamma shape of the slow channel [tuned]
    # --- disturbances --------------------------------------------------------------------------
    harmonics: tuple[float, ...] = field(default=DEFAULT_HARMONICS)  #: ripple lines, Hz [physics]
    ripple_amp: float = 1.0  #: amplitude at ripple_ref_freq, A [tuned]
    ripple_ref_freq: float = 180.0  #: reference frequency of the 1/f amplitude law, Hz [tuned]
    ripple_exponent: float = -1.0  #: A_h ~ (f_h / f_ref)^exponent [tuned]
    harmonic_spread: float = 2.0  #: per-harmonic factor U(0, harmonic_spread) [tuned]
    spill_factor_lo: float = 0.4  #: per-spill ripple factor U(lo, hi) [tuned]
    spill_factor_hi: float = 1.6
    mains_freq: float = 60.0  #: nominal mains frequency, Hz [fact]
    mains_jitter: float = 0.3  #: rms of the per-spill mains frequency, Hz [tuned]
    ou_sigma: float = 0.05  #: Ornstein-Uhlenbeck current noise, rms A [tuned]
    ou_tau: float = 2e-4  #: its correlation time, s [tuned]
    meas_noise: float = 0.01  #: multiplicative white noise of the monitor, rms [tuned]
    # --- lines outside the ripple law (an identified machine's; none in the model) ---------
    extra_lines: tuple[float, ...] = ()  #: frequencies of ripple lines not in `harmonics`, Hz
    extra_amps: tuple[float, ...] = ()  #: their amplitudes at a per-spill factor of 1, A

    def __post_init__(self) -> None:
        for name in ("harmonics", "extra_lines", "extra_amps"):
            value = getattr(self, name)
            if isinstance(value, list):
                object.__setattr__(self, name, tuple(value))
        _check_int("cycles", self.cycles, 2, 1_000_000)
        _check("dt", self.dt, 0.0, 1.0, lo_open=True)
        _check_int("substeps", self.substeps, 1, 1000)
        _check_int("latency", self.latency, 1, 1000)
        _check("current_max", self.current_max, 0.0, 1e4, lo_open=True)
        if self.clip is not None:
            _check("clip", self.clip, 0.0, self.current_max, lo_open=True)
        if self.slew is not None:
            _check("slew", self.slew, 0.0, 1e4, lo_open=True)
        _check("f_screen", self.f_screen, 0.0, 1e9, lo_open=True)
        _check("q0", self.q0, 0.0, 1000.0, lo_open=True)
        _check("q_res", self.q_res, self.q0, 1000.0, lo_open=True)
        _check("i_span", self.i_span, 0.0, self.current_max, lo_open=True)
        if not isinstance(self.ramp_precompensate, bool):
            raise ValueError(
                f"SpillConfig.ramp_precompensate must be True or False, got {self.ramp_precompensate!r}"
            )
        _check("c0", self.c0, 0.0, 50.0, lo_open=True)
        _check("f_end", self.f_end, 0.0, 1.0 - math.exp(-self.c0), lo_open=True, hi_open=True)
        _check_int("transit_shape", self.transit_shape, 1, 64)
        _check("transit_mean", self.transit_mean, self.transit_shape * self.dt_sub, 1.0)
        _check("slow_fraction", self.slow_fraction, 0.0, 1.0)
        _check_int("slow_shape", self.slow_shape, 1, 64)
        _check("slow_mean", self.slow_mean, self.slow_shape * self.dt_sub, 1.0)
        if not self.harmonics or len(self.harmonics) > 1000:
            raise ValueError("SpillConfig.harmonics must hold 1 to 1000 frequencies")
        for f in self.harmonics:
            _check("harmonics[...]", f, 0.0, 0.5 / self.dt_sub, lo_open=True)
        _check("ripple_amp", self.ripple_amp, 0.0, 100.0)
        _check("ripple_ref_freq", self.ripple_ref_freq, 0.0, 1e6, lo_open=True)
        _check("ripple_exponent", self.ripple_exponent, -4.0, 4.0)
        _check("harmonic_spread", self.harmonic_spread, 0.0, 10.0)
        _check("spill_factor_lo", self.spill_factor_lo, 0.0, 10.0)
        _check("spill_factor_hi", self.spill_factor_hi, self.spill_factor_lo, 10.0)
        _check("mains_freq", self.mains_freq, 0.0, 1e4, lo_open=True)
        _check("mains_jitter", self.mains_jitter, 0.0, 0.1 * self.mains_freq)
        _check("ou_sigma", self.ou_sigma, 0.0, 100.0)
        _check("ou_tau", self.ou_tau, 0.0, 1.0, lo_open=True)
        _check("meas_noise", self.meas_noise, 0.0, 0.5)
        if not isinstance(self.extra_lines, tuple) or not isinstance(self.extra_amps, tuple):
            raise ValueError("SpillConfig.extra_lines and extra_amps must be sequences of numbers")
        if len(self.extra_lines) != len(self.extra_amps) or len(self.extra_lines) > MAX_EXTRA_LINES:
            raise ValueError(
                f"SpillConfig.extra_lines and extra_amps must have the same length, at most "
                f"{MAX_EXTRA_LINES}, got {len(self.extra_lines)} and {len(self.extra_amps)}"
            )
        for f in self.extra_lines:
            _check("extra_lines[...]", f, 0.0, 0.5 / self.dt_sub, lo_open=True)
        for a in self.extra_amps:
            _check("extra_amps[...]", a, 0.0, 100.0)

    # --- derived quantities -------------------------------------------------------------------
    @property
    def dt_sub(self) -> float:
        """Sub-step length, s."""
        return self.dt / self.substeps

    @property
    def steps(self) -> int:
        """Sub-steps per spill, T x M."""
        return self.cycles * self.substeps

    @property
    def delta0(self) -> float:
        """Distance of the bare tune from the resonance."""
        return self.q_res - self.q0

    @property
    def gain(self) -> float:
        """Tune change per ampere, G = delta0 / I_span."""
        return self.delta0 / self.i_span

    @property
    def f0(self) -> float:
        """Circulating fraction at the start, 1 - exp(-c0)."""
        return 1.0 - math.exp(-self.c0)

    @property
    def r_nom(self) -> float:
        """Nominal released fraction per cycle, (F0 - F_end) / T."""
        return (self.f0 - self.f_end) / self.cycles

    @property
    def tau_screen(self) -> float:
        """Time constant of the screening low-pass, 1 / (2 pi f_scr)."""
        return 1.0 / (2.0 * math.pi * self.f_screen)

    def disturbance_free(self) -> SpillConfig:
        """The same machine with no ripple, no current noise and no measurement noise."""
        return replace(self, ripple_amp=0.0, ou_sigma=0.0, meas_noise=0.0)

    @property
    def lines(self) -> tuple[float, ...]:
        """Every ripple line of the machine, Hz: the harmonics, then the extra lines."""
        return self.harmonics + self.extra_lines

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain mapping; the extra lines only when there are any, so that the
        keys of everything built for a machine without them (model.pt, experiment cells) stay."""
        out = asdict(self)
        if not self.extra_lines:
            del out["extra_lines"], out["extra_amps"]
        return out

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in fields(cls)]
