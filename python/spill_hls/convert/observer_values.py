"""The machine-dependent constants of the observer op (IR.md section 4): every value that depends on
the SpillConfig and the tuned ObserverParams, as float32, laid out in a design's line slots.

`convert` takes them for the model's own machine; `spill-hls constants` for another machine, to be
written into a converted design at run time (hls/constants.py). Unused line slots get zero
frequency, zero prior variance and zero random walk: their coefficients stay exactly 0.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from spill_hls.controllers.observer import HarmonicObserver, bank_scale, priors, transit_filter
from spill_hls.errors import SpillHlsError
from spill_hls.ir.ops.observer import MAX_COMPARTMENTS, MAX_HYPOTHESES, MAX_LINES, float32
from spill_hls.sim.model import cycle_matrices, programmed_ramp


def _arr(v: Any) -> list[float]:
    return [float32(x) for x in np.asarray(v, dtype=np.float64).reshape(-1)]


def _slots(v: np.ndarray, used: int, slots: int) -> np.ndarray:
    """(..., used) line values -> (..., slots), the unused slots zero."""
    out = np.zeros((*v.shape[:-1], slots), dtype=np.float64)
    out[..., :used] = v
    return out


def observer_values(c: HarmonicObserver, slots: int | None = None) -> dict[str, Any]:
    """`c`'s sizes (cycles, substeps, compartments, hypotheses, lines used) and its constants (the
    latency, the op's SCALARS and ARRAYS) for a design of `slots` line slots (default: its lines)."""
    cfg, p = c.config, c.params
    if not c.hypotheses.fixed:
        raise SpillHlsError(
            "cannot convert the self-calibrating observer (machine or line hypotheses) yet: only "
            "the fixed observer (builtin:observer) has an FPGA kernel"
        )
    if cfg.slew is not None:
        raise SpillHlsError("cannot convert an observer built for a slew-limited supply (SpillConfig.slew)")
    f, th = transit_filter(cfg)
    nc, nh = f.shape[0] - 2, len(cfg.lines)
    slots = nh if slots is None else slots
    for what, v, top in (
        ("transit compartments", nc, MAX_COMPARTMENTS),
        ("ripple lines", slots, MAX_LINES),
        ("mains hypotheses", p.bank, MAX_HYPOTHESES),
    ):
        if v > top:
            raise SpillHlsError(f"observer: {v} {what}, the kernel takes at most {top}")
    if nh > slots:
        raise SpillHlsError(f"observer: {nh} ripple lines, the design has {slots} line slots")
    m = cfg.substeps
    wf, _ = cycle_matrices(cfg)  # column m: I_f at the cycle's end from [I_f0, cmd_1..M]
    nu = _slots((1.0 + bank_scale(p))[:, None] * np.asarray(cfg.lines, dtype=np.float64)[None, :], nh, slots)
    prior_var, walk = priors(cfg, p)  # [cos (nh), sin (nh), bias, E_0]

    def regression(v: np.ndarray) -> np.ndarray:
        return np.concatenate([_slots(v[:nh], nh, slots), _slots(v[nh : 2 * nh], nh, slots), v[2 * nh :]])

    return {
        "cycles": cfg.cycles,
        "substeps": m,
        "compartments": nc,
        "hypotheses": p.bank,
        "lines_used": nh,
        "latency": cfg.latency,
        "w_if": float32(wf[0, m]),
        "current_max": float32(cfg.current_max),
        "plant_clip": float32(-1.0 if cfg.clip is None else cfg.clip),
        "r_nom": float32(cfg.r_nom),
        "r_nom2": float32(cfg.r_nom**2),
        "meas_noise": float32(cfg.meas_noise),
        "gate": float32(p.gate),
        "release_var": float32(p.release_std**2),
        "noise_scale": float32(p.noise_scale),
        "noise_floor2": float32(p.noise_floor**2),
        "c0": float32(cfg.c0),
        "span": float32(cfg.i_span),
        "e_lo": float32(math.exp(-cfg.c0) * 0.999),
        "e_hi": float32(1.0 - 1e-9),
        "bias_gain": float32(p.bias_gain),
        "nowcast": float32(p.nowcast),
        "tau": float32(cfg.tau_screen),
        "dt_sub": float32(cfg.dt_sub),
        "forget": float32(p.forget),
        "e0_mean": float32(p.e0_mean),
        "half_cycle": float32((m - 1) / 2.0),
        "action_gain": float32(p.action_gain),
        "w_cmd": _arr(wf[1:, m]),
        "ramp": _arr(programmed_ramp(cfg)),
        "tf": _arr(f),
        "th": _arr(th),
        "nu": _arr(nu),
        "omega": _arr(2.0 * math.pi * nu),
        "prior_var": _arr(regression(prior_var)),
        "q": _arr(regression(walk)),
    }
