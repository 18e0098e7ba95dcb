"""Spill batches for training and evaluation: the named seed sets, drawn once, sliced or tiled."""

from __future__ import annotations

from collections.abc import Sequence

import torch

from spill_hls.sim import SpillBatch, SpillConfig


def draw(
    seeds: Sequence[int],
    config: SpillConfig | None = None,
    *,
    device: str | torch.device = "cpu",
    dtype: torch.dtype = torch.float32,
) -> SpillBatch:
    """The spills of `seeds` (one realisation per seed, whatever the batch)."""
    return SpillBatch.draw(list(seeds), config or SpillConfig(), device=device, dtype=dtype)


def subset(spills: SpillBatch, index: torch.Tensor | Sequence[int] | slice) -> SpillBatch:
    """The spills at `index` of a drawn batch, without drawing them again."""
    if isinstance(index, slice):
        if index == slice(0, spills.size):
            return spills
        index = range(spills.size)[index]
    idx = torch.as_tensor(index, dtype=torch.long)
    return SpillBatch(
        tuple(spills.seeds[i] for i in idx.tolist()),
        spills.config,
        spills.current[idx.to(spills.device)],
        spills.meas[idx.to(spills.device)],
    )


def tile(spills: SpillBatch, times: int) -> SpillBatch:
    """The batch repeated `times` times, block after block: index k * M + m is spill m."""
    return SpillBatch(
        spills.seeds * times, spills.config, spills.current.repeat(times, 1, 1), spills.meas.repeat(times, 1)
    )


def chunks(n: int, size: int) -> list[slice]:
    """Slices covering range(n) in pieces of at most `size`."""
    return [slice(i, min(i + size, n)) for i in range(0, n, max(1, size))]
