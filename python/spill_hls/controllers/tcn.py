"""TCN controller: causal dilated Conv1d layers over the most recent errors, run in streaming form.

Each layer's input is zero-padded on the left (a standard causal TCN), so computing only the
newest output of each layer from a line buffer of its input is exact: the torch step and the
HLS kernel are the same computation. The default receptive field (59 samples) fits the
paper's 60-sample window. Longer dilations may reach a whole spill (MAX_RECEPTIVE_FIELD): a
distilled TCN needs more than one mains period (16.7 ms, 167 ticks) of history to follow the
ripple (bench/results/observer.md: RF 511 distils to 0.740 where RF 59 gives 0.676 validation).
With `feedback` the first layer also reads the previous applied action (a second input channel,
as the GRU's second input): the network can then separate the ripple from its own correction.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from spill_hls.controllers.base import TorchController, limit_action

DILATIONS = (1, 2, 4, 8, 14)  #: the default (the paper's): a 59-sample receptive field
WINDOW = 60  #: the paper's TCN window, samples (the default dilations reach 59)
#: The longest receptive field: a whole spill (430 ticks) and a little more; line buffers of
#: (kernel_size - 1) x dilation + 1 entries per layer stay small (257 x channels at dilation 128).
MAX_RECEPTIVE_FIELD = 512
#: Layers at most: with kernel_size 1 the receptive field no longer bounds them, and each costs
#: channels^2 weights (a 406-byte-per-layer model file could ask for tens of GB).
MAX_LAYERS = 16


class TCNController(TorchController):
    kind = "tcn"

    def __init__(
        self,
        channels: int = 16,
        kernel_size: int = 3,
        dilations: tuple[int, ...] | list[int] | None = None,
        clip: float | None = None,
        feedback: bool = False,
    ) -> None:
        super().__init__(clip)
        if not isinstance(feedback, bool):
            raise ValueError(f"feedback must be true or false, got {feedback!r}")
        self.feedback = feedback
        dilations = DILATIONS if dilations is None else dilations
        if not 1 <= len(dilations) <= MAX_LAYERS:  # bounded before anything is built (a model file sets it)
            raise ValueError(f"a TCN has 1 to {MAX_LAYERS} layers (dilations), got {len(dilations)}")
        dilations = tuple(int(d) for d in dilations)
        if not (1 <= channels <= 256 and 1 <= kernel_size <= 16 and dilations):
            raise ValueError("channels in [1, 256], kernel_size in [1, 16], at least one dilation")
        if any(d < 1 for d in dilations):
            raise ValueError(f"dilations must be >= 1, got {dilations}")
        self.channels, self.kernel_size, self.dilations = channels, kernel_size, dilations
        if self.receptive_field > MAX_RECEPTIVE_FIELD:
            raise ValueError(f"receptive field {self.receptive_field} exceeds {MAX_RECEPTIVE_FIELD} samples")
        ins = [2 if feedback else 1] + [channels] * (len(dilations) - 1)
        self.convs = nn.ModuleList(
            nn.Conv1d(i, channels, kernel_size, dilation=d) for i, d in zip(ins, dilations, strict=True)
        )
        self.head = nn.Linear(channels, 1)

    def conv_layers(self) -> list[nn.Conv1d]:
        """The layers, typed (a ModuleList's items are plain Modules to a type checker)."""
        return [conv for conv in self.convs if isinstance(conv, nn.Conv1d)]

    @property
    def receptive_field(self) -> int:
        return 1 + (self.kernel_size - 1) * sum(self.dilations)

    def reset_state(self, batch: int, device: torch.device, dtype: torch.dtype) -> None:
        # One line buffer per layer holding the last (k-1)*d+1 inputs of that layer: the rule of the
        # IR's conv1d_stream.buffer_length, not imported (controllers sit above the IR and its C++
        # core); the emulator-vs-torch tests fail if the two ever disagree.
        k = self.kernel_size
        self._lines = [
            torch.zeros(batch, conv.in_channels, (k - 1) * d + 1, device=device, dtype=dtype)
            for conv, d in zip(self.conv_layers(), self.dilations, strict=True)
        ]
        self._prev_action = torch.zeros(batch, 1, device=device, dtype=dtype)

    def take_applied(self, applied: torch.Tensor) -> None:
        """The action actually applied this tick (another controller's, under DAgger) is the next
        tick's previous-action input (a feedback TCN only)."""
        self._prev_action = applied.unsqueeze(-1)

    def step_error(self, e: torch.Tensor) -> torch.Tensor:
        x = torch.cat([e.unsqueeze(-1), self._prev_action], -1) if self.feedback else e.unsqueeze(-1)
        new_lines = []
        for i, (conv, buf) in enumerate(zip(self.conv_layers(), self._lines, strict=True)):
            buf = torch.cat([buf[:, :, 1:], x.unsqueeze(-1)], dim=-1)
            new_lines.append(buf)
            taps = buf[:, :, :: conv.dilation[0]]  # (B, C_in, k), oldest first
            x = torch.einsum("bik,oik->bo", taps, conv.weight)
            if conv.bias is not None:
                x = x + conv.bias
            if i < len(self.convs) - 1:
                x = torch.relu(x)
        self._lines = new_lines
        a = self.head(torch.relu(x)).squeeze(-1)
        self._prev_action = limit_action(a, self.clip).unsqueeze(-1)
        return a

    def hyperparameters(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "channels": self.channels,
            "kernel_size": self.kernel_size,
            "dilations": list(self.dilations),
        }
        if self.feedback:  # a TCN without it keeps its model.pt unchanged
            out["feedback"] = True
        return out
