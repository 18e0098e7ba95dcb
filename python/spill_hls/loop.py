"""The closed loop, the only one in the project: T cycles of any controller against spills.

Cycle k: the model integrates the cycle with the action the controller gave after cycle k-1
(zero before the first sample), the controller reads the new sample s_k and gives a_k.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from spill_hls.controllers.base import Controller
from spill_hls.sim.disturbance import SpillBatch
from spill_hls.sim.model import SpillModel
from spill_hls.sim.sdf import sdf


@dataclass
class LoopResult:
    """Traces of a closed-loop run, each (B, T), and the SDF of each spill (B,)."""

    intensity: torch.Tensor  #: observed normalised intensity s_k
    action: torch.Tensor  #: controller output a_k (A), given after reading s_k
    current: torch.Tensor  #: commanded quadrupole current at the end of cycle k (A)
    sdf: torch.Tensor


def run_loop(
    controller: Controller,
    spills: SpillBatch,
    model: SpillModel | None = None,
    *,
    truncate: int | None = None,
    observed: torch.Tensor | None = None,
) -> LoopResult:
    """Run all cycles of `controller` against `spills`; differentiable when grad is enabled.

    `observed` (B, T): a factor on each sample before the controller reads it, 0 where the
    monitor sees no beam (`spill_hls.sim.gaps.random_gaps`); the model goes on as before, and the
    recorded intensity and the SDF are those of what the controller read.

    `truncate` K: every K cycles the plant's and the controller's state are detached, so
    gradients reach back at most K cycles (truncated backpropagation through time; the forward
    values are unchanged). The controller needs `detach_state()` (every TorchController has it).
    """
    if truncate is not None and not (isinstance(truncate, int) and truncate >= 1):
        raise ValueError(f"truncate must be a positive number of cycles or None, got {truncate!r}")
    model = model or SpillModel.for_spills(spills)
    if observed is not None:
        if tuple(observed.shape) != (spills.size, model.config.cycles):
            raise ValueError(
                f"observed must be (spills, cycles) = ({spills.size}, {model.config.cycles}), "
                f"got {tuple(observed.shape)}"
            )
        observed = observed.to(device=spills.device, dtype=spills.dtype)
    state = model.initial_state(spills)
    controller.reset(spills)
    action = torch.zeros(spills.size, device=spills.device, dtype=spills.dtype)
    s_list, a_list, c_list = [], [], []
    for k in range(model.config.cycles):
        if truncate is not None and k and k % truncate == 0:
            state.detach_()
            controller.detach_state()  # type: ignore[attr-defined]
            action = action.detach()
        s = model.step(state, action)
        if observed is not None:
            s = s * observed[:, k]
        action = controller.step(s)
        if action.dim() != 1:
            action = action.reshape(-1)
        s_list.append(s)
        a_list.append(action)
        c_list.append(state.current)
    intensity = torch.stack(s_list, 1)
    return LoopResult(intensity, torch.stack(a_list, 1), torch.stack(c_list, 1), sdf(intensity))
