"""Test vectors of a generated project, computed from the float model at conversion (the backend gets
them as data, hls/vectors.py): intensity sequences, the float model's actions on them, and
the bound within which the fixed-point csim must follow the float model.

The sequences are the observed intensity of the first evaluation spills run open loop (spill_hls.sim
through spill_hls.loop with the zero-action OpenLoop controller): the ripple, transients and
spikes the controller meets in the real loop, unregulated, so every controller sees the same
inputs and no controller is needed to make them (0.1 s for 20 spills). The bound follows from the
precision: for the TCN (a finite window, no feedback) and for the PID (while it neither saturates
nor clamps) it is a worst-case error propagation through every cast and quantised constant; for
the GRU, whose recurrence admits no useful worst case, it is a loose sanity bound (5 % of the
largest action plus 16 LSB), and bit accuracy is `spill-hls verify`'s job.

The harmonic observer (alone or under a residual GRU) is the exception: it replays its own
actions through its model of the machine, so open-loop samples contradict it (its gates flip and
its estimates part from any reference). Its sequences are those of its own float closed loop,
which it explains exactly.
"""

from __future__ import annotations

import copy
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import torch

from spill_hls.controllers import PIDController, TCNController, TorchController
from spill_hls.controllers.base import spill_config_of
from spill_hls.controllers.baselines import OpenLoop
from spill_hls.controllers.observer import HarmonicObserver
from spill_hls.controllers.residual import ObserverResidual
from spill_hls.hls.vectors import Vectors
from spill_hls.ir import IR
from spill_hls.ir.ops.base import Signal
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig
from spill_hls.sim.sets import evaluation_seeds

SPILLS = 20


def open_loop_intensity(
    spills: int = SPILLS, config: SpillConfig | None = None
) -> tuple[np.ndarray, list[int]]:
    """(spills, cycles) observed intensity of the first evaluation spills, unregulated; their seeds."""
    seeds = evaluation_seeds(spills)
    with _one_thread(), torch.no_grad():
        batch = SpillBatch.draw(seeds, config or SpillConfig(), device="cpu", dtype=torch.float64)
        return run_loop(OpenLoop(), batch).intensity.numpy().copy(), seeds


@contextmanager
def _one_thread() -> Iterator[None]:
    """Small per-step tensors: extra torch threads only contend (0.1 s becomes 1 to 10 s on 2 busy cores)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def float_actions(controller: TorchController, intensity: np.ndarray) -> np.ndarray:
    """The float model's actions (float64), spill-start reset, one step per sample."""
    c = copy.deepcopy(controller).double().eval()
    s = torch.as_tensor(intensity, dtype=torch.float64)
    with _one_thread(), torch.no_grad():
        c.reset_state(s.shape[0], torch.device("cpu"), torch.float64)
        return torch.stack([c.step(s[:, t]) for t in range(s.shape[1])], 1).numpy()


def _input_error(ir: IR, intensity: np.ndarray) -> float:
    inp = ir.input_precision
    q = np.asarray(inp.raw_to_float(inp.quantize_raw(intensity)))
    return float(np.max(np.abs(q - intensity.reshape(-1))))


def _tcn_bound(c: TCNController, ir: IR, intensity: np.ndarray) -> float:
    """Each layer's worst-case error from the one before, on the magnitudes the float TCN reaches."""
    x = torch.as_tensor(intensity - 1.0, dtype=torch.float64).unsqueeze(1)
    eps = _input_error(ir, intensity)
    with torch.no_grad():
        for conv, ly in zip(c.convs, ir.layers[: len(c.convs)], strict=True):
            assert isinstance(conv, torch.nn.Conv1d) and conv.bias is not None
            pad = (conv.kernel_size[0] - 1) * conv.dilation[0]
            y = torch.relu(
                torch.nn.functional.conv1d(
                    torch.nn.functional.pad(x, (pad, 0)),
                    conv.weight.double(),
                    conv.bias.double(),
                    dilation=conv.dilation[0],
                )
            )
            eps = ly.error_bound(ir, Signal(eps, float(x.abs().max()), float(y.abs().max())))
            x = y
        y = torch.einsum("bct,oc->bot", x, c.head.weight.double()) + c.head.bias.double()[None, :, None]
        eps = ir.layers[-1].error_bound(ir, Signal(eps, float(x.abs().max()), float(y.abs().max())))
    return eps + ir.output.precision.lsb  # the bound is truncated into the output type


def _pid_bound(c: PIDController, ir: IR, intensity: np.ndarray, expected: np.ndarray) -> float:
    """Valid while the float PID neither saturates nor clamps its integrator (else: inf)."""
    e = intensity - 1.0
    integral = np.cumsum(e, axis=1)
    if np.abs(integral).max() >= c.integral_limit or np.abs(expected).max() >= ir.output.bound:
        return float("inf")
    ly = ir.layers[0]  # a PID controller's IR is its one PID layer
    signal = Signal(
        _input_error(ir, intensity),
        float(np.abs(e).max()),
        ticks=e.shape[1],
        state_max=float(np.abs(integral).max()),
    )
    return ly.error_bound(ir, signal) + ir.output.precision.lsb


def make_vectors(controller: TorchController, ir: IR, spills: int = SPILLS) -> Vectors:
    """Inputs, float expectations and the csim tolerance for a project."""
    loop = "open-loop"
    if isinstance(controller, (HarmonicObserver, ObserverResidual)):
        intensity, seeds = closed_loop_intensity(controller, spills)
        loop = "closed-loop"
    else:
        intensity, seeds = open_loop_intensity(spills, spill_config_of(controller))
    expected = float_actions(controller, intensity)
    tol, kind = float("inf"), "worst-case"
    if isinstance(controller, TCNController) and not controller.feedback:
        # (a feedback TCN is recurrent through its action, like a GRU: no worst-case bound)
        tol = _tcn_bound(controller, ir, intensity)
    elif isinstance(controller, PIDController):
        tol = _pid_bound(controller, ir, intensity, expected)
    if not np.isfinite(tol):
        tol = 0.05 * float(np.abs(expected).max()) + 16 * ir.output.precision.lsb
        kind = "sanity"
    return Vectors(intensity, expected, tol, kind, seeds, loop)


def closed_loop_intensity(controller: TorchController, spills: int = SPILLS) -> tuple[np.ndarray, list[int]]:
    """(spills, cycles) observed intensity of the first evaluation spills under `controller` (float64)."""
    seeds = evaluation_seeds(spills)
    c = copy.deepcopy(controller).double().eval()
    with _one_thread(), torch.no_grad():
        batch = SpillBatch.draw(seeds, spill_config_of(c), device="cpu", dtype=torch.float64)
        return run_loop(c, batch).intensity.numpy().copy(), seeds
