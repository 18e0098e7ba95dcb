"""The model's impulse response from action to intensity, and the distillation loss built on it."""

from __future__ import annotations

import torch

from spill_hls.controllers import PIDController
from spill_hls.controllers.baselines import Replay
from spill_hls.loop import run_loop
from spill_hls.sim.sets import training_seeds
from spill_hls.training.distill import response_loss
from spill_hls.training.response import action_response
from spill_hls.training.spills import draw

torch.set_num_threads(1)


def test_response_matches_a_finite_difference_of_the_plant() -> None:
    """h[j] is ds_k / da_{k-1-j}: nudging one replayed action moves s_k by h[j] x the nudge."""
    pid = PIDController()
    k, lags, n = 200, 8, 6
    h = action_response(pid, spills=n, lags=lags, ticks=(k,))
    assert h[0] == 0.0  # latency 2: a_{k-1} has not reached s_k yet
    assert h[1] > 0.1 and h[2] > h[1] and h[3] < 0  # the beam answers the change of the current
    with torch.no_grad():
        applied = run_loop(pid, draw(training_seeds(n))).action.double()
    batch = draw(training_seeds(n), dtype=torch.float64)

    def s_k(actions: torch.Tensor) -> float:  # the plant in float64, the actions replayed
        with torch.no_grad():
            return float(run_loop(Replay(actions), batch).intensity[:, k].mean())

    base, delta = s_k(applied), 1e-3
    for j in (1, 2, 3):
        nudged = applied.clone()
        nudged[:, k - 1 - j] += delta
        assert abs((s_k(nudged) - base) / delta - float(h[j])) < 0.02 * abs(float(h[j])) + 1e-3


def test_response_loss_is_the_intensity_error_the_action_error_causes() -> None:
    labels = torch.zeros(4, 50)
    offset = torch.full((4, 50), 0.5)
    kernel = torch.tensor([0.0, 1.0, -1.0])  # s answers the change of the action, one tick late
    # a constant offset causes no intensity error (but its first tick): only the plain term is left
    assert torch.isclose(response_loss(offset, labels, kernel, 0.0), torch.tensor(0.25 / 50))
    assert torch.isclose(response_loss(offset, labels, kernel, 0.1), torch.tensor(0.25 / 50 + 0.025))
    jitter = 0.5 * (-1.0) ** torch.arange(50.0).expand(4, 50)
    assert response_loss(jitter, labels, kernel, 0.0) > 0.9  # (0.5 + 0.5)^2 on every tick but one
    # the loss is the convolution: a one-tap kernel [0, 1] is the delayed plain squared error
    err = torch.randn(4, 50)
    delayed = err[:, :-1].square().mean() * 49 / 50
    assert torch.isclose(response_loss(err, labels, torch.tensor([0.0, 1.0]), 0.0), delayed)
