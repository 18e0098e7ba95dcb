"""observer: the harmonic observer's tick in IEEE float32 (firmware/spill_observer.h, ops/observer.h
`observer`, IR.md section 4): transit Kalman filter, separatrix from the mass balance, the bank of
censored harmonic EKFs mixed by likelihood, the action on the predicted ripple.

Its interface is fixed point like every op (the error e in, the action in the output tensor's
precision out, the action applied after the previous tick from the `prev_action` state tensor);
its state and arithmetic are float32, every constant a float32 value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, ClassVar, Literal

import numpy as np

from spill_hls.ir.core import check
from spill_hls.ir.ops.base import Op
from spill_hls.ir.precision import Precision

if TYPE_CHECKING:
    from spill_hls.ir.ir import IR

#: The emulator's bounds on the sizes (cpp/emulator/ops/observer.hpp, ObserverConsts).
MAX_LINES, MAX_HYPOTHESES, MAX_COMPARTMENTS = 32, 64, 32


def float32(v: float) -> float:
    """`v` rounded to the nearest float32, as a Python float (exactly representable in C++ as f)."""
    return float(np.float32(v))


@dataclass(kw_only=True)
class Observer(Op):
    OP = "observer"
    CLASSES = ()  # float32 throughout: no precision a config may set
    PRECISIONS = ("accum",)
    #: The float32 scalars, in ir.json's order (the emulator reads them by these names).
    SCALARS: ClassVar[tuple[str, ...]] = (
        "w_if",
        "current_max",
        "plant_clip",
        "r_nom",
        "r_nom2",
        "meas_noise",
        "gate",
        "release_var",
        "noise_scale",
        "noise_floor2",
        "c0",
        "span",
        "e_lo",
        "e_hi",
        "bias_gain",
        "nowcast",
        "tau",
        "dt_sub",
        "forget",
        "e0_mean",
        "half_cycle",
        "action_gain",
    )
    ARRAYS: ClassVar[tuple[str, ...]] = ("w_cmd", "ramp", "tf", "th", "nu", "omega", "prior_var", "q")

    name: str
    inputs: list[str]
    output: str
    prev_action: str  # state tensor (1), the output's precision: the action applied last tick
    reuse_factor: int  # products per float lane: the row loops unroll by the lanes (pragmas only)
    accum: Precision  # no accumulator: the result's precision (the common field every op has)
    cycles: int  # control cycles per spill (the programmed ramp's length)
    substeps: int  # the spill model's sub-steps per cycle
    latency: int  # cycles from an action to its effect (a run-time constant, <= max_latency)
    max_latency: int = 0  # the latency queue's depth fixed at conversion (0, older ir.json: latency)
    compartments: int  # transit compartments nc (the filter's state has nc + 2)
    lines: int  # ripple-line slots H (the regression's state has 2H + 2); unused slots are zero
    hypotheses: int  # mains-frequency hypotheses of the bank
    w_if: float  # screening: I_f <- w_if I_f + sum_j w_cmd[j] cmd_j, per cycle
    current_max: float  # the power supply's rail, A
    plant_clip: float  # the plant's action clip, A (<= 0: none)
    r_nom: float  # nominal release per cycle (beam fraction), and its square
    r_nom2: float
    meas_noise: float  # the monitor's multiplicative noise
    gate: float  # release (R_nom units) above which a cycle counts as extracting
    release_var: float  # prior variance of one cycle's release
    noise_scale: float  # inflation of the released-beam variance
    noise_floor2: float  # current-domain noise floor, A^2
    c0: float  # stable action at the start
    span: float  # I_span, A
    e_lo: float  # the clamp of E = beam outside the separatrix
    e_hi: float
    bias_gain: float  # share of the bias the action cancels
    nowcast: float  # share of the newest residual current the action cancels
    tau: float  # screening time constant, s
    dt_sub: float  # sub-step, s
    forget: float  # per-tick forgetting of the log-likelihoods
    e0_mean: float  # prior mean of E_0
    half_cycle: float  # (substeps - 1) / 2: the middle of a cycle, in sub-steps
    action_gain: float = 1.0  # share of the predicted correction applied (older ir.json: 1)
    w_cmd: list[float]  # (substeps,)
    ramp: list[float]  # (cycles * substeps,) programmed current, A
    tf: list[float]  # (nt, nt) the transit filter's cycle map, nt = compartments + 2
    th: list[float]  # (nt,) its observation vector
    nu: list[float]  # (hypotheses, lines) line frequencies, Hz
    omega: list[float]  # (hypotheses, lines) the same in rad/s
    prior_var: list[float]  # (2H + 2,) prior variances of [cos, sin, bias, E_0]
    q: list[float]  # (2H + 2,) their random walks per tick
    op: Literal["observer"] = "observer"

    def state(self) -> list[str]:
        return [self.prev_action]

    @property
    def n(self) -> int:
        return 2 * self.lines + 2

    @property
    def nt(self) -> int:
        return self.compartments + 2

    @property
    def latency_max(self) -> int:
        """The deepest latency the design's queue holds (max_latency, or latency in older ir.json)."""
        return self.max_latency or self.latency

    def array_sizes(self) -> dict[str, int]:
        """The length of every ARRAYS constant, from the sizes (the constants block's layout)."""
        nb_nh = self.hypotheses * self.lines
        return {
            "w_cmd": self.substeps,
            "ramp": self.cycles * self.substeps,
            "tf": self.nt * self.nt,
            "th": self.nt,
            "nu": nb_nh,
            "omega": nb_nh,
            "prior_var": self.n,
            "q": self.n,
        }

    def constants_words(self) -> int:
        """Float32 words of the run-time constants block: the latency, the SCALARS, the ARRAYS."""
        return 1 + len(self.SCALARS) + sum(self.array_sizes().values())

    def float_state(self) -> int:
        """Floats of state per spill (kernels.h's static struct; the emulator's block)."""
        n, nt, k = self.n, self.nt, self.hypotheses
        return 6 + max(self.latency_max - 1, 1) + nt + nt * nt + k * n + k * n * n + k

    def products(self) -> int:
        """Float multiplications of one tick, with a gap in every hypothesis (the longest path):
        the bank's covariance products dominate (hypotheses x 3 n^2)."""
        n, nt, nc, k, h, m = self.n, self.nt, self.compartments, self.hypotheses, self.lines, self.substeps
        sincos, exp_, log_ = 9, 9, 7  # the polynomial evaluations of spill_observer.h
        ndtr = 12 + log_ + exp_
        bank = k * (h * (sincos + 1) + 2 * h + n * n + n + 4 + log_ + 6 + ndtr + 3 + n + 2 * n * n + 1)
        residual = k * (h * (sincos + 1) + 2 * h + log_ + 4)
        predict = k * (h * (sincos + 1) + 2 * h + 1 + 4 * h + 2)
        transit = 3 * nt * nt + 4 * nt + nc * nc + nc + 2 * nt**3 + 6
        return 1 + m + transit + bank + k * exp_ + residual + predict

    def multipliers(self, products: int | None = None) -> int:
        """Float multipliers: the products shared over the reuse factor (the bank's II)."""
        return max(1, math.ceil((self.products() if products is None else products) / self.reuse_factor))

    def reuse_text(self) -> str:
        return f"{self.reuse_factor} ({self.multipliers()} float multiply-add lanes)"

    def datapath_text(self) -> str:
        return f"float32 inside ({self.float_state():,} floats of state)"

    def constant_count(self) -> int:
        return len(self.SCALARS) + sum(len(getattr(self, a)) for a in self.ARRAYS)

    def check(self, ir: IR, n_in: int) -> None:
        w = self.name
        check(n_in == 1 and ir.tensor(self.output).size == 1, f"{w}: sizes")
        pa = ir.tensor(self.prev_action)
        check(
            pa.role == "state" and pa.size == 1 and ir.output.feedback == self.prev_action,
            f"{w}: prev_action must be the output's feedback, a state tensor of size 1",
        )
        check(1 <= self.cycles <= 1 << 20 and 1 <= self.substeps <= 1000, f"{w}: cycles / substeps")
        check(1 <= self.latency <= 64, f"{w}: latency {self.latency} outside [1, 64]")
        check(
            self.max_latency == 0 or self.latency <= self.max_latency <= 64,
            f"{w}: max_latency {self.max_latency} outside [latency {self.latency}, 64]",
        )
        check(
            1 <= self.compartments <= MAX_COMPARTMENTS, f"{w}: compartments outside [1, {MAX_COMPARTMENTS}]"
        )
        check(1 <= self.lines <= MAX_LINES, f"{w}: lines outside [1, {MAX_LINES}]")
        check(1 <= self.hypotheses <= MAX_HYPOTHESES, f"{w}: hypotheses outside [1, {MAX_HYPOTHESES}]")
        for name, size in self.array_sizes().items():
            check(
                len(getattr(self, name)) == size,
                f"{w}.{name}: {len(getattr(self, name))} values, expected {size}",
            )
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in self.SCALARS or f.name in self.ARRAYS:
                values = v if isinstance(v, list) else [v]
                check(
                    all(math.isfinite(x) and float32(x) == x for x in values),
                    f"{w}.{f.name}: not float32 values",
                )
        check(0.0 < self.e_lo <= self.e_hi and self.c0 > 0.0, f"{w}: needs 0 < e_lo <= e_hi and c0 > 0")
