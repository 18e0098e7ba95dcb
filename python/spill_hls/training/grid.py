"""PID by grid search: every gain triplet of a bounded grid on the same M training spills.

All triplets run as one batch (triplet k drives copies k*M .. k*M+M-1 of the M spills, gains as
length-B vectors); the triplet with the highest mean SDF wins. The batch is split into pieces
only where it would exceed `max_batch` runs (memory), which changes nothing in the result.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import asdict, dataclass

import torch

from spill_hls.controllers import PIDController
from spill_hls.loop import run_loop
from spill_hls.sim import SpillConfig
from spill_hls.sim.sets import training_seeds, validation_seeds
from spill_hls.training.common import TrainResult, tune_threads
from spill_hls.training.evaluate import per_spill_sdf
from spill_hls.training.spills import chunks, draw, tile


def _lin(lo: float, hi: float, n: int) -> tuple[float, ...]:
    return tuple(round(float(v), 6) for v in torch.linspace(lo, hi, n))


@dataclass(frozen=True)
class PIDGrid:
    """The bounded grid of gains (per-cycle units: A per unit of normalised-intensity error)."""

    gp: tuple[float, ...] = _lin(0.0, 0.6, 7)
    gi: tuple[float, ...] = _lin(0.05, 0.8, 16)
    gd: tuple[float, ...] = _lin(0.0, 0.6, 7)

    def triplets(self) -> torch.Tensor:
        """(K, 3) every combination (gp, gi, gd) of the grid."""
        return torch.tensor(list(itertools.product(self.gp, self.gi, self.gd)))

    @classmethod
    def small(cls) -> PIDGrid:
        """A 3 x 4 x 3 grid for tests and --quick runs."""
        return cls(_lin(0.0, 0.4, 3), _lin(0.1, 0.7, 4), _lin(0.0, 0.4, 3))


def grid_scores(
    grid: PIDGrid,
    seeds: list[int],
    config: SpillConfig | None = None,
    *,
    clip: float | None = None,
    max_batch: int = 20_000,
    device: str | torch.device = "cpu",
) -> tuple[torch.Tensor, torch.Tensor]:
    """(triplets (K, 3), mean SDF of each triplet over the spills (K,))."""
    trip = grid.triplets()
    spills = draw(seeds, config, device=device)
    m, k = spills.size, trip.shape[0]
    per_piece = max(1, max_batch // m)  # triplets per piece
    sdf = torch.empty(k * m, dtype=torch.float64)
    with torch.no_grad():
        for piece in chunks(k, per_piece):
            g = trip[piece].repeat_interleave(m, 0).to(device)
            pid = PIDController(g[:, 0], g[:, 1], g[:, 2], clip=clip).to(device)
            batch = tile(spills, piece.stop - piece.start)
            sdf[piece.start * m : piece.stop * m] = run_loop(pid, batch).sdf.to("cpu", torch.float64)
    return trip, sdf.reshape(k, m).mean(1)


def train_pid_grid(
    n_train: int = 10,
    *,
    grid: PIDGrid | None = None,
    clip: float | None = None,
    config: SpillConfig | None = None,
    n_val: int = 200,
    device: str | torch.device = "cpu",
) -> TrainResult:
    """The best triplet of `grid` on the first `n_train` training spills, as a PIDController."""
    tune_threads()
    grid = grid or PIDGrid()
    start = time.perf_counter()
    seeds = training_seeds(n_train)
    trip, score = grid_scores(grid, seeds, config, clip=clip, device=device)
    best = int(torch.argmax(score))
    gp, gi, gd = (float(v) for v in trip[best])
    pid = PIDController(gp, gi, gd, clip=clip)
    val = per_spill_sdf(pid, validation_seeds(n_val), config, device=device).mean().item()
    wall = time.perf_counter() - start
    prov = {
        "method": "pid-grid",
        "training_seeds": [seeds[0], seeds[-1] + 1],
        "train_spills": n_train,
        "loss": "highest mean SDF over the training spills",
        "grid": asdict(grid),
        "grid_triplets": int(trip.shape[0]),
        "train_sdf": float(score[best]),
        "validation_spills": n_val,
        "validation_sdf": val,
        "wall_s": round(wall, 2),
        "gains": {"gp": gp, "gi": gi, "gd": gd},
    }
    return TrainResult(pid, prov, wall)
