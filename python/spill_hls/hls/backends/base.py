"""What a backend is: the files it renders and copies, the headers its csim builds against, and the
schedule it builds each op with, so that the estimator costs what the generated code asks for."""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spill_hls.errors import SpillHlsError
from spill_hls.ir.ops.base import Op


@dataclass(frozen=True)
class Unroll:
    """One loop's unroll factor, a constant of the layer's config that a SPILL_UNROLL line reads."""

    name: str  #: the config member (kernels.h reads CFG::name)
    factor: int
    loop: str  #: which loop, for the comment in parameters.h


@dataclass(frozen=True)
class Schedule:
    """How a backend builds one op: the unroll factors its loops get, the multipliers that follow
    (one entry per product the estimator costs: (W,) for a dense layer, (W_ih, W_hh) for a GRU,
    the float lanes for the observer), and what of the op's reuse factor it does not build."""

    unrolls: tuple[Unroll, ...] = ()
    multipliers: tuple[int, ...] = ()
    #: knobs the backend cannot realise as asked; the estimate states each one
    unbuilt: tuple[str, ...] = ()


@dataclass(frozen=True)
class Backend:
    """A backend: its rendered files, its verbatim headers, its csim's include folders and its
    schedule of each op (`schedules`, by op name: an op without one is refused)."""

    name: str
    #: (template, file written) rendered for every project, in order; templates are found in this
    #: backend's folder first, then in hls_templates/
    files: tuple[tuple[str, str], ...]
    #: (file of this backend's folder, file written), copied as they are
    copied: tuple[tuple[str, str], ...]
    #: the header folders under include/ its csim compiles against (cpp/ of the package)
    includes: tuple[str, ...]
    #: {op name: the op's schedule}, each taking its own op class
    schedules: dict[str, Callable[[Any], Schedule]] = field(repr=False)
    #: what SPILL_UNROLL(n) means to this backend's compiler, for the comments in parameters.h
    unroll_spelling: str = "unroll {n}"
    #: writes what no template renders (the rtl backend's hardware), given the IR and the folder
    generate: Callable[[Any, Path], Any] | None = field(default=None, repr=False)

    @property
    def folder(self) -> Path:
        return Path(__file__).resolve().parent / self.name

    def schedule(self, op: Op) -> Schedule:
        """How this backend builds `op`: its loops' unroll factors and the multipliers they make."""
        fn = self.schedules.get(op.op)
        if fn is None:
            raise SpillHlsError(f"backend {self.name} cannot build op {op.op!r} ({op.name})")
        return fn(op)


def op_schedules(backend_package: str) -> dict[str, Callable[[Any], Schedule]]:
    """{op name: schedule} from a backend's `ops` package: each module, named after its op, holds
    the op's `schedule(ly)` (so a new op adds a file to each backend, and no list is edited)."""
    package = importlib.import_module(f"{backend_package}.ops")
    return {
        m.name: importlib.import_module(f"{package.__name__}.{m.name}").schedule
        for m in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name)
    }


def divisor_at_most(n: int, limit: int) -> int:
    """The largest divisor of n that is at most `limit` (>= 1)."""
    return max(d for d in range(1, min(n, max(1, limit)) + 1) if n % d == 0)


def nest_unrolls(trips: tuple[int, ...], budget: int) -> tuple[int, ...]:
    """Unroll factors of a loop nest (trip counts outermost first) that run at most `budget`
    products at once: the innermost loop unrolls by its largest divisor within the budget, the next
    one out only once those inside are unrolled whole. Divisors keep every iteration full, so the
    nest takes exactly products / (product of the factors) iterations."""
    out = [1] * len(trips)
    for k in reversed(range(len(trips))):
        out[k] = divisor_at_most(trips[k], budget)
        if out[k] < trips[k]:
            break
        budget //= out[k]
    return tuple(out)
