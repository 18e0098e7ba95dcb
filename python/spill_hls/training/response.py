"""The spill model's small-signal response: how the intensity answers a change of the action.

An action error costs SDF through the intensity deviations it causes. To first order these are
the action error convolved with the model's impulse response h, where h[j] = ds_k / da_{k-1-j}
(the action a_{k-1} answers sample s_{k-1}). On the calibrated model h is about
[0, 0.7, 1.4, -0.9, -0.7, -0.3, -0.1, ...] per A: the loop latency delays it, it sums to about
zero (the beam answers the *change* of the quadrupole current), and its gain peaks near 1.5 kHz
(60 Hz: 0.23, 1.5 kHz: 2.6). A white action error of 0.1 A rms adds 0.1^2 * sum(h^2) = 0.04 to
the intensity variance, which is what the closed loop measures (the observer loses 0.027 SDF).
Distillation fits the student in this metric (`training.distill.response_loss`).
"""

from __future__ import annotations

import torch

from spill_hls.controllers.base import Controller
from spill_hls.controllers.baselines import Replay
from spill_hls.loop import run_loop
from spill_hls.sim import SpillConfig
from spill_hls.sim.sets import training_seeds
from spill_hls.training.spills import draw

#: Output ticks at which the response is taken (spread over the spill's extraction), averaged.
TICKS = (120, 200, 280, 360)


def action_response(
    controller: Controller,
    spill_config: SpillConfig | None = None,
    *,
    spills: int = 64,
    lags: int = 32,
    ticks: tuple[int, ...] = TICKS,
    device: str | torch.device = "cpu",
) -> torch.Tensor:
    """h (lags,): the mean of ds_k / da_{k-1-j} over `spills` training spills and `ticks`,
    along the closed-loop trajectory of `controller` (the actions it applied, replayed)."""
    batch = draw(training_seeds(spills), spill_config, device=device)
    cfg = batch.config
    if not ticks or min(ticks) < lags or max(ticks) >= cfg.cycles:
        raise ValueError(f"ticks must lie in [{lags}, {cfg.cycles})")
    with torch.no_grad():
        applied = run_loop(controller, batch).action  # (B, T), a_k answering s_k
    actions = applied.clone().requires_grad_(True)
    samples = run_loop(Replay(actions), batch).intensity  # the same loop, differentiable in them
    h = torch.zeros(lags, dtype=torch.float64)
    for k in ticks:
        (g,) = torch.autograd.grad(samples[:, k].sum(), actions, retain_graph=True)
        h += g[:, k - lags : k].flip(1).sum(0).double().cpu()  # j = 0 is a_{k-1}
    return (h / (len(ticks) * batch.size)).float()
