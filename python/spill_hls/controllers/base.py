"""The controller interface the closed loop drives, and the output limiter all controllers share.

A controller is anything with `reset(spills)` (start of a batch of spills) and `step(s)` (newest
normalised intensity of each spill, shape (B,), to the action in amperes, shape (B,)).
Trainable controllers are `torch.nn.Module`s deriving from `TorchController`.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import torch
from torch import nn

#: The quadrupole power supply's range is [0, 80] A; no action can exceed the rail.
RAIL_AMPS = 80.0


@runtime_checkable
class Controller(Protocol):
    """What the loop needs: reset for a batch of spills, then one step per 0.1 ms tick."""

    def reset(self, spills: Any) -> None: ...

    def step(self, s: torch.Tensor) -> torch.Tensor: ...


#: What an infinite intensity sample reads as (the error s - 1), far beyond any real spill's.
ERROR_LIMIT = 1e6


def limit_action(a: torch.Tensor, clip: float | None) -> torch.Tensor:
    """Clip to the action limit (if any) and the 80 A rail, as the hardware output stage does."""
    bound = RAIL_AMPS if clip is None else min(float(clip), RAIL_AMPS)
    return torch.clamp(a, -bound, bound)


def spill_config_of(controller: Any) -> Any:
    """The SpillConfig a model-based controller was built for (its `config`, or that of the
    observer inside it), or None for a controller that carries none (a GRU, a TCN, the PID)."""
    for c in (controller, getattr(controller, "observer", None)):
        cfg = getattr(c, "config", None)
        if cfg is not None:
            return cfg
    return None


class TorchController(nn.Module):
    """Base of the trainable controllers: the input is the error e = s - 1, the output is limited.

    Subclasses implement `reset_state(batch, device, dtype)`, `step_error(e)` and
    `hyperparameters()`; `kind` names them in model.pt.
    """

    kind: str = ""

    def __init__(self, clip: float | None = None) -> None:
        super().__init__()
        if clip is not None and not (0.0 < float(clip) <= RAIL_AMPS):
            raise ValueError(f"clip must be in (0, {RAIL_AMPS}] A or None, got {clip}")
        self.clip = None if clip is None else float(clip)

    def reset(self, spills: Any) -> None:
        p = next(self.parameters(), None)
        device = getattr(spills, "device", p.device if p is not None else "cpu")
        dtype = getattr(spills, "dtype", p.dtype if p is not None else torch.float32)
        self.reset_state(int(spills.size), torch.device(device), dtype)

    def step(self, s: torch.Tensor) -> torch.Tensor:
        # A non-finite sample (a broken monitor) would make the recurrent state NaN for the rest
        # of the spill (L10): NaN reads as no error, +-inf as a large finite one, as the FPGA's
        # saturating input does.
        e = torch.nan_to_num(s - 1.0, nan=0.0, posinf=ERROR_LIMIT, neginf=-ERROR_LIMIT)
        return limit_action(self.step_error(e), self.clip)

    def reset_state(self, batch: int, device: torch.device, dtype: torch.dtype) -> None:
        raise NotImplementedError

    def step_error(self, e: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def take_applied(self, applied: torch.Tensor) -> None:
        """The action actually applied this tick, when it was not this controller's own (another
        controller's under DAgger): ignored by controllers whose only input is the error."""

    def hyperparameters(self) -> dict[str, Any]:
        raise NotImplementedError

    def detach_state(self) -> None:
        """Cut the autograd history of the recurrent state (its tensors and lists of tensors),
        of this controller and of the controllers inside it: truncated backpropagation."""
        for module in self.modules():
            for name, value in list(vars(module).items()):
                if isinstance(value, torch.Tensor) and not isinstance(value, nn.Parameter):
                    setattr(module, name, value.detach())
                elif isinstance(value, list) and value and all(isinstance(v, torch.Tensor) for v in value):
                    setattr(module, name, [v.detach() for v in value])

    def parameter_count(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def summary(self) -> str:
        hp = ", ".join(f"{k}={v}" for k, v in self.hyperparameters().items())
        return f"{self.kind.upper()}({hp}): {self.parameter_count():,} parameters"
