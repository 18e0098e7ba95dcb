"""The fixed-point emulator as a controller: the C++ interpreter of an IR, stepped by the one loop.

`EmulatedController(ir)` has `reset(spills)` and `step(s)` like every controller, so
`spill_hls.loop.run_loop(EmulatedController(ir), spills)` runs the hardware's arithmetic in the
closed loop. It records what it saw (the intensity samples) and what it answered (the raw action
words), which is exactly what the csim comparison needs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from spill_hls.emulator import emulator
from spill_hls.ir import IR, load_ir
from spill_hls.memory import check_memory

#: Bytes the emulator keeps per tensor word and spill (int64 words).
WORD_BYTES = 8


class Emulator:
    """The raw C++ emulator of one IR for a batch of spills (numpy in, numpy out)."""

    def __init__(self, ir: IR | str | Path, batch: int, threads: int = 1, misround: bool = False) -> None:
        self.ir = ir if isinstance(ir, IR) else load_ir(ir)
        words = sum(t.size for t in self.ir.tensors)
        check_memory(WORD_BYTES * int(batch) * words, f"the emulator of {int(batch)} spills of {words} words")
        self._em = emulator(self.ir.to_dict(), int(batch), int(threads))  # ir.json's schema
        self._em.misround = bool(misround)

    @property
    def batch(self) -> int:
        return int(self._em.batch)

    @property
    def all_fast(self) -> bool:
        return bool(self._em.all_fast)

    def reset(self, spills: np.ndarray | list[int] | None = None) -> None:
        """Clear the state of the listed spills (all if None): the start of their spill."""
        idx = np.arange(self.batch) if spills is None else np.asarray(spills, dtype=np.int64).reshape(-1)
        self._em.reset(idx.tolist())

    def step(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One tick of every spill: s (batch,) -> (actions as float64, raw action words as int64)."""
        return self._em.step(np.ascontiguousarray(s, dtype=np.float64).reshape(-1))

    def overflows(self) -> dict[str, tuple[int, int]]:
        """{variable: (saturations, wraps)} since construction or `clear_overflows`."""
        return {k: (int(v[0]), int(v[1])) for k, v in self._em.counters().items()}

    def clear_overflows(self) -> None:
        self._em.clear_counters()

    def tensor(self, name: str) -> np.ndarray:
        """Raw words (batch, size) of a tensor (its value after the last tick)."""
        names = [t.name for t in self.ir.tensors]
        return self._em.tensor(names.index(name))


class EmulatedController:
    """A controller for spill_hls.loop.run_loop that runs the IR in fixed point (bit-exact with the csim).

    Records the samples it was given (`inputs`, (B, T) float64) and its raw action words (`raw`,
    (B, T) int64) since the last reset.
    """

    def __init__(self, ir: IR | str | Path, threads: int = 1, misround: bool = False) -> None:
        self.ir = ir if isinstance(ir, IR) else load_ir(ir)
        self.threads = threads
        self.misround = misround
        self.emulator: Emulator | None = None
        self._inputs: list[np.ndarray] = []
        self._raw: list[np.ndarray] = []

    def reset(self, spills: Any) -> None:
        batch = int(spills.size) if hasattr(spills, "size") and not callable(spills.size) else int(spills)
        if self.emulator is None or self.emulator.batch != batch:
            self.emulator = Emulator(self.ir, batch, self.threads, self.misround)
        else:
            self.emulator.reset()
        self.emulator.clear_overflows()
        self._inputs, self._raw = [], []

    def step(self, s: torch.Tensor) -> torch.Tensor:
        if self.emulator is None:
            raise RuntimeError("EmulatedController.step before reset")
        x = s.detach().to("cpu", torch.float64).numpy().reshape(-1)
        action, raw = self.emulator.step(x)
        self._inputs.append(x.copy())
        self._raw.append(raw)
        return torch.as_tensor(action, dtype=s.dtype, device=s.device)

    @property
    def inputs(self) -> np.ndarray:
        return np.stack(self._inputs, 1) if self._inputs else np.zeros((0, 0))

    @property
    def raw(self) -> np.ndarray:
        return np.stack(self._raw, 1) if self._raw else np.zeros((0, 0), dtype=np.int64)

    def overflows(self) -> dict[str, tuple[int, int]]:
        return self.emulator.overflows() if self.emulator is not None else {}
