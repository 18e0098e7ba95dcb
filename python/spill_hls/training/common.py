"""What all trainers share: seeding, device and thread choice, and the result they return."""

from __future__ import annotations

import os
import random
from dataclasses import dataclass, field
from typing import Any

import torch

from spill_hls.controllers import TorchController
from spill_hls.errors import SpillHlsError


@dataclass
class TrainResult:
    """A trained controller, what produced it (model.pt provenance) and how long it took."""

    controller: TorchController
    provenance: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0
    history: list[dict[str, float]] = field(default_factory=list)


def seed_everything(seed: int) -> torch.Generator:
    """Seed python and torch; returns a CPU generator for shuffling, so runs are repeatable."""
    random.seed(seed)
    torch.manual_seed(seed)
    gen = torch.Generator()
    gen.manual_seed(seed)
    return gen


def resolve_device(name: str | None) -> torch.device:
    """'cpu', 'cuda' (refused where absent) or None (cuda when present, else cpu)."""
    if name is None or name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise SpillHlsError("--device cuda: no CUDA device is available here")
    if name not in ("cpu", "cuda"):
        raise SpillHlsError(f"--device must be cpu or cuda, got {name!r}")
    return torch.device(name)


def available_cpus() -> int:
    """The CPUs this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def env_threads(name: str) -> int | None:
    """A thread count from the environment variable `name` (None if unset or empty): a positive
    integer, clamped to the CPUs available (L4: 'abc' was a traceback, 20000 a libgomp failure,
    100000 a segfault)."""
    text = os.environ.get(name, "").strip()
    if not text:
        return None
    try:
        n = int(text)
    except ValueError:
        raise SpillHlsError(f"{name} must be a whole number of threads, got {text[:40]!r}") from None
    if n < 1:
        raise SpillHlsError(f"{name} must be at least 1, got {n}")
    return min(n, available_cpus())


def tune_threads() -> int:
    """Intra-op threads: SPILL_HLS_THREADS if set (at most the CPUs available), else 1.

    The loop is about a dozen small ops per cycle, so intra-op threading only adds
    synchronisation: measured on 2 shared cores, a GRU16 Adam step at batch 32 took 0.65 s
    with 1 thread and 9 s with 2 (bench/bench_training.py). Set the variable to override.
    """
    torch.set_num_threads(env_threads("SPILL_HLS_THREADS") or 1)
    return torch.get_num_threads()


def kernel_threads() -> int:
    """Threads of the C++ training kernels: SPILL_HLS_KERNEL_THREADS if set (at most the CPUs
    available), else the CPUs this process may use (at most 8). Unlike the loop's small ops, they
    split whole sequences between threads, so a second core nearly halves a teacher-forced step
    (bench/results/training_speed.md).
    """
    return env_threads("SPILL_HLS_KERNEL_THREADS") or max(1, min(8, available_cpus()))
