"""The paper's experiments: tables 1-3 and figures 1-2, as Markdown + JSON (+ PNG).

Every table cell (train one controller, evaluate it on the same evaluation spills) is its own
result file DIR/cells/NAME-HASH.json, HASH a digest of the cell's whole configuration (method,
sizes, training budget, spill-model configuration, spill-hls version): a rerun skips the cells
already done, so full tables can be built up over several runs or machines. A cell shared by
two tables (GRU+SL H=64 is both table 1's GRU row and table 3's 37.44K row) is trained once.
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import functools
import hashlib
import json
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import torch

from spill_hls import __version__
from spill_hls.artifact import model_sha256, resolve_model_path, save_model
from spill_hls.errors import SpillHlsError
from spill_hls.outputs import atomic_path, write_text_atomic
from spill_hls.sim import SpillConfig, summarize
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.training.distill import DistillConfig, distill
from spill_hls.training.evaluate import oracle_sdf, per_spill_sdf
from spill_hls.training.experiment_files import check_experiment_outputs
from spill_hls.training.grid import PIDGrid, train_pid_grid
from spill_hls.training.pid_gd import PIDGDConfig, train_pid_gd
from spill_hls.training.supervised import SLConfig, train_supervised

#: The paper's tables (PAPER.md), shown beside ours for comparison.
PAPER = {
    "table1": (
        ["10", "100", "1000"],
        {
            "PID+GS": ["0.680 ± 0.136", "0.683 ± 0.137", "0.683 ± 0.137"],
            "PID+GD": ["0.636 ± 0.150", "0.634 ± 0.150", "0.635 ± 0.150"],
            "GRU+SL": ["0.719 ± 0.296", "0.908 ± 0.112", "0.919 ± 0.092"],
            "TCN+SL": ["0.646 ± 0.155", "0.751 ± 0.165", "0.793 ± 0.145"],
        },
    ),
    "table2": (
        ["3 A", "5 A", "10 A"],
        {
            "PID+GS": ["0.601 ± 0.152", "0.631 ± 0.151", "0.649 ± 0.152"],
            "PID+GD": ["0.570 ± 0.151", "0.577 ± 0.150", "0.574 ± 0.150"],
            "GRU+SL": ["0.768 ± 0.173", "0.801 ± 0.163", "0.860 ± 0.143"],
            "TCN+SL": ["0.763 ± 0.165", "0.787 ± 0.154", "0.800 ± 0.136"],
        },
    ),
    "table3": (
        ["10", "100", "1000"],
        {
            "2.45K": ["0.812 ± 0.141", "0.823 ± 0.133", "0.869 ± 0.113"],
            "9.51K": ["0.774 ± 0.165", "0.897 ± 0.116", "0.902 ± 0.102"],
            "37.44K": ["0.719 ± 0.296", "0.908 ± 0.112", "0.919 ± 0.092"],
            "148.61K": ["0.809 ± 0.139", "0.912 ± 0.110", "0.931 ± 0.091"],
        },
    ),
}

METHOD_LABEL = {
    "pid-grid": "PID+GS",
    "pid-gd": "PID+GD",
    "gru": "GRU+SL",
    "tcn": "TCN+SL",
    "observer": "Observer",
    "gru-distill": "GRU, distilled",
    "tcn-distill": "TCN, distilled",
}
#: Methods whose result depends on the training seed (the grid and the observer's search do not).
SEEDED = ("pid-gd", "gru", "tcn", "gru-distill", "tcn-distill")


@dataclass(frozen=True)
class Budget:
    """Training budget of every cell of a run (the fields a cell's method uses are in its hash).

    GRU/TCN+SL: 1 - mean SDF at lr 3e-3 with cosine decay (bench/results/tables README,
    "Training probe": it beat the paper's L_SL at equal budget), batch 256: at 128 the
    1000-spill cells diverged after 25 steps, and the loop is bound by per-op overhead, so a
    bigger batch costs little (GRU-16 step: 0.36 s at 64 spills, 0.41 s at 128, 1 thread).
    Wider GRUs get lr x sqrt(sl_lr_width / H): at 3e-3 a GRU-64 diverged after 25 steps even
    at batch 256, at 1.5e-3 it trains (bench/results/tables/README.md).
    """

    sl_steps: int = 500
    sl_batch: int = 256
    sl_lr: float = 3e-3
    sl_lr_width: int = 16  #: GRUs wider than this get lr x sqrt(sl_lr_width / H)
    sl_loss: str = "sdf"  #: sl (the paper's L_SL) or sdf (1 - mean SDF)
    sl_schedule: str = "cosine"
    sl_val_spills: int = 64
    sl_val_every: int = 25
    sl_patience: int = 12
    gd_steps: int = 60
    gd_batch: int = 32
    grid: str = "default"  #: default or small
    pid_val_spills: int = 200
    obs_rounds: int = 1  #: observer: passes of the coordinate search
    obs_factors: tuple[float, ...] = (0.6, 0.8, 1.25, 1.6)
    obs_val_spills: int = 200
    dist_rounds: int = 8  #: distilled GRU/TCN: DAgger rounds from dist_teacher (DistillConfig)
    #: the distilled cells' teacher: the observer with its residual GRU, the strongest causal
    #: controller (distilled GRUs gain 0.009 over builtin:observer as teacher, observer.md)
    dist_teacher: str = "builtin:observer-gru16"
    dist_epochs: int = 20
    dist_val_spills: int = 200
    eval_spills: int = 1000
    seeds: int = 1  #: training seeds per cell of a seeded method (SEEDED)

    def __post_init__(self) -> None:
        if not 1 <= self.seeds <= 100:
            raise SpillHlsError(f"--seeds must be in [1, 100], got {self.seeds}")

    @classmethod
    def quick(cls) -> Budget:
        return cls(
            sl_steps=1,
            sl_batch=2,
            sl_val_spills=2,
            sl_val_every=1,
            gd_steps=1,
            gd_batch=2,
            grid="small",
            pid_val_spills=2,
            obs_factors=(2.0,),
            obs_val_spills=2,
            dist_rounds=1,
            dist_epochs=1,
            dist_val_spills=2,
            eval_spills=8,
        )

    def lr_for(self, cell: Cell) -> float:
        """The learning rate of a GRU/TCN+SL cell: sl_lr, scaled down for wide GRUs."""
        if cell.method == "gru" and cell.hidden > self.sl_lr_width:
            return self.sl_lr * math.sqrt(self.sl_lr_width / cell.hidden)
        return self.sl_lr

    def fields_for(self, method: str) -> dict[str, Any]:
        """The budget fields that determine a cell of `method` (its hash covers only these)."""
        prefix = {
            "pid-grid": ("grid",),
            "pid-gd": ("gd_",),
            "observer": ("obs_",),
            "gru-distill": ("dist_",),
            "tcn-distill": ("dist_",),
        }.get(method, ("sl_",))
        shared = ("pid_val_spills",) if method.startswith("pid") else ()
        return {
            k: v for k, v in asdict(self).items() if k.startswith(prefix) or k in shared or k == "eval_spills"
        }


@dataclass(frozen=True)
class Cell:
    """One table cell: a method, its size, its training-set size and its action clip."""

    method: str
    train_spills: int
    hidden: int = 16
    clip: float | None = None
    seed: int = 0

    @property
    def name(self) -> str:
        h = f"-h{self.hidden}" if self.method in ("gru", "tcn", *DISTILLED) else ""
        c = "" if self.clip is None else f"-clip{self.clip:g}"
        seed = f"-s{self.seed}" if self.seed else ""
        return f"{self.method}{h}-n{self.train_spills}{c}{seed}"


@functools.lru_cache(maxsize=1)
def physics_fingerprint() -> str:
    """Digest of one open-loop training spill and one evaluation spill, simulated in float64 and
    rounded to 1e-6.

    Catches a change of the spill model's code (disturbance draw, physics) that keeps its
    configuration, so cached cells computed on another model are not reused. In float64: the
    float32 trace drifts 3e-5 from it over 430 cycles, so another CPU's float32 rounding can move
    a sample across a 1e-4 step and the cache would not carry across machines (likely why the
    cells of 2026-12-15 do not match their keys on the machine of 2026-12-22); in float64 the
    nearest rounding boundary lies 5e-10 away, a million ulps.
    """
    from spill_hls.controllers.baselines import OpenLoop
    from spill_hls.loop import run_loop
    from spill_hls.training.spills import draw

    with torch.no_grad():
        trace = run_loop(OpenLoop(), draw([0, evaluation_seeds(1)[0]], dtype=torch.float64)).intensity
    rounded = torch.round(trace * 1e6).to(torch.int64).numpy().tobytes()
    return hashlib.sha256(rounded).hexdigest()[:12]


def cell_key(cell: Cell, budget: Budget) -> str:
    """Digest of everything that determines a cell's result.

    A batch larger than the training set is the whole set, so the key holds the batch in
    effect: raising the batch size does not invalidate the cells of small training sets.
    """
    if hasattr(cell, "key_parts"):  # a cell that is not a training (experiment adaptation's)
        parts = {**cell.key_parts(budget), "version": __version__, "physics": physics_fingerprint()}
        return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:12]
    fields = budget.fields_for(cell.method)
    for name in ("sl_batch", "gd_batch"):
        if name in fields:
            fields[name] = min(fields[name], cell.train_spills)
    if "sl_lr" in fields:  # likewise the rate in effect, not the rule
        fields["sl_lr"] = budget.lr_for(cell)
        del fields["sl_lr_width"]
    what: dict[str, Any] = {
        "cell": asdict(cell),
        "budget": fields,
        "spill_config": SpillConfig().to_dict(),
        "version": __version__,
        "physics": physics_fingerprint(),
    }
    if cell.method in DISTILLED:  # the recipe's defaults and the teacher's bytes decide it too
        recipe = distill_config(cell, budget)
        teacher = model_sha256(resolve_model_path(recipe.teacher))
        what["recipe"] = {**asdict(recipe), "teacher_sha256": teacher}
    blob = json.dumps(what, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


#: Methods whose cells are distilled from builtin:observer (training.distill).
DISTILLED = ("gru-distill", "tcn-distill")


def distill_config(cell: Cell, budget: Budget) -> DistillConfig:
    """The DistillConfig of a distilled cell: what train_cell trains and cell_key digests."""
    return DistillConfig(
        kind=cell.method.removesuffix("-distill"),
        hidden=cell.hidden,
        train_spills=cell.train_spills,
        rounds=budget.dist_rounds,
        epochs=budget.dist_epochs,
        val_spills=budget.dist_val_spills,
        teacher=budget.dist_teacher,
        clip=cell.clip,
        seed=cell.seed,
    )


def train_cell(cell: Cell, budget: Budget, device: torch.device, progress: bool):
    """Train the controller of a cell with the run's budget; returns a TrainResult."""
    if cell.method == "pid-grid":
        grid = PIDGrid.small() if budget.grid == "small" else PIDGrid()
        return train_pid_grid(
            cell.train_spills, grid=grid, clip=cell.clip, n_val=budget.pid_val_spills, device=device
        )
    if cell.method == "observer":
        from spill_hls.training.observer_tune import ObserverTuneConfig, train_observer

        tune = ObserverTuneConfig(
            train_spills=cell.train_spills,
            rounds=budget.obs_rounds,
            factors=tuple(budget.obs_factors),
            val_spills=budget.obs_val_spills,
            clip=cell.clip,
        )
        return train_observer(tune, device=device, progress=progress)
    if cell.method in DISTILLED:
        return distill(distill_config(cell, budget), device=device, progress=progress)
    if cell.method == "pid-gd":
        gd = PIDGDConfig(
            train_spills=cell.train_spills,
            clip=cell.clip,
            steps=budget.gd_steps,
            batch=budget.gd_batch,
            seed=cell.seed,
            val_spills=budget.pid_val_spills,
            val_every=max(1, min(10, budget.gd_steps)),
        )
        return train_pid_gd(gd, device=device, progress=progress)
    cfg = SLConfig(
        kind=cell.method,
        hidden=cell.hidden,
        train_spills=cell.train_spills,
        clip=cell.clip,
        steps=budget.sl_steps,
        batch=budget.sl_batch,
        lr=budget.lr_for(cell),
        seed=cell.seed,
        val_spills=budget.sl_val_spills,
        val_every=budget.sl_val_every,
        patience=budget.sl_patience,
        loss=budget.sl_loss,
        schedule=budget.sl_schedule,
    )
    return train_supervised(cfg, device=device, progress=progress)


class CellLock:
    """NAME-HASH.lock while a run trains that cell, so parallel runs on one folder share the work.

    The lock is the kernel's (flock) on that file, which it releases when its holder dies however
    it dies: an empty lock left by a kill, or one naming a PID the system has since reused, is free
    (M11). The file says "host pid"; one naming another host is respected (a file system may not
    share locks between machines). The holder unlinks it before letting go, and a lock taken on a
    file that was unlinked meanwhile is retried on the new one.
    """

    def __init__(self, path: Path) -> None:
        self.path, self.fd = path, -1

    @property
    def held(self) -> bool:
        return self.fd >= 0

    def acquire(self) -> bool:
        while True:
            fd = os.open(self.path, os.O_CREAT | os.O_RDWR | os.O_NOFOLLOW, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                return False  # a live run holds it
            try:
                current = os.stat(self.path, follow_symlinks=False).st_ino
            except FileNotFoundError:
                current = -1
            if current != os.fstat(fd).st_ino:  # its holder unlinked it after our open: again
                os.close(fd)
                continue
            words = os.pread(fd, 256, 0).split()
            if len(words) == 2 and words[0] != platform.node().encode():
                os.close(fd)  # another machine's, on a file system that may not share locks: respect it
                return False
            os.ftruncate(fd, 0)
            os.write(fd, f"{platform.node()} {os.getpid()}\n".encode())
            self.fd = fd
            return True

    def release(self) -> None:
        if self.held:
            self.path.unlink(missing_ok=True)
            os.close(self.fd)
            self.fd = -1


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _record_problem(rec: Any, cell: Cell) -> str | None:
    """What is wrong with a cell file's record for `cell` (None: nothing), so that a truncated or
    conflicted file cannot reach the tables as a traceback (M10)."""
    if not isinstance(rec, dict):
        return f"a JSON {type(rec).__name__}, not an object"
    if rec.get("cell") != json.loads(json.dumps(asdict(cell))):
        return "it records another cell"
    if hasattr(cell, "compute"):  # experiment adaptation's records
        steps, base = rec.get("steps"), rec.get("baselines")
        fine = (
            isinstance(steps, list)
            and all(isinstance(s, dict) and _number(s.get("sdf_mean")) for s in steps)
            and isinstance(base, dict)
            and all(isinstance(b, dict) and _number(b.get("sdf_mean")) for b in base.values())
            and _number(rec.get("wall_s"))
            and isinstance(rec.get("label"), str)
        )
        return None if fine else "its steps, baselines, wall_s or label are missing or of the wrong type"
    for key in ("sdf_mean", "sdf_std", "train_wall_s"):
        if not _number(rec.get(key)):
            return f"{key} is not a finite number"
    for key in ("label", "model", "device", "date"):
        if not isinstance(rec.get(key), str):
            return f"{key} is not a string"
    spills = rec.get("per_spill_sdf")
    if not (isinstance(spills, list) and all(_number(v) for v in spills)):
        return "per_spill_sdf is not a list of numbers"
    return None


def read_cell(path: Path, cell: Cell) -> dict[str, Any] | None:
    """A cached cell's record, or None for a file that does not hold one (truncated, a merge
    conflict, another cell's): it is moved aside to NAME-HASH.json.bad, said in one line, and the
    cell counts as not run (retrained when the run may train it)."""
    try:
        rec = json.loads(path.read_bytes().decode("utf-8"))
        why = _record_problem(rec, cell)
    except (OSError, ValueError, RecursionError) as exc:
        rec, why = None, f"not readable JSON ({type(exc).__name__})"
    if why is None:
        return rec
    bad = path.with_name(path.name + ".bad")
    try:
        os.replace(path, bad)
    except OSError:
        pass  # another run moved it first, or the folder is read-only: it is still not used
    print(f"warning: {path}: not a cell record ({why}); moved to {bad.name}, cell not used", file=sys.stderr)
    return None


class CellCache:
    """Cell results on disk, DIR/cells/NAME-HASH.json (+ the trained model NAME-HASH.pt)."""

    def __init__(
        self, root: Path, budget: Budget, device: torch.device, progress: bool, max_new: int | None
    ) -> None:
        self.dir = root / "cells"
        self.budget, self.device, self.progress = budget, device, progress
        self.max_new, self.new = max_new, 0
        self.foreign: set[Path] = set()  # locks of cells left to other runs (waited for at the end)

    def path(self, cell: Cell) -> Path:
        return self.dir / f"{cell.name}-{cell_key(cell, self.budget)}.json"

    def get(self, cell: Cell) -> dict[str, Any] | None:
        """The cell's result: from the cache, or trained now (None once max_new is reached)."""
        path = self.path(cell)
        if path.is_file():
            record = read_cell(path, cell)
            if record is not None:
                return record
        if self.max_new is not None and self.new >= self.max_new:
            return None
        self.dir.mkdir(parents=True, exist_ok=True)
        lock = CellLock(path.with_suffix(".lock"))
        if not lock.acquire():  # another run is training this cell right now
            print(f"{cell.name}: left to the run that holds {lock.path} (not run here)", file=sys.stderr)
            self.foreign.add(lock.path)
            return None
        try:
            self.new += 1
            return self._train(cell, path)
        finally:
            lock.release()

    def _train(self, cell: Cell, path: Path) -> dict[str, Any]:
        record, model = compute_cell(cell, self.budget, self.device, self.progress, path.stem)
        return self.store(cell, record, model)

    def store(self, cell: Cell, record: dict[str, Any], model: bytes | None) -> dict[str, Any]:
        """Write a computed cell (its record and model.pt bytes) into the cache, atomically."""
        path = self.path(cell)
        self.dir.mkdir(parents=True, exist_ok=True)
        if model is not None:  # a cell that trains nothing has no model file
            with atomic_path(path.with_suffix(".pt")) as tmp:
                Path(tmp).write_bytes(model)
        write_text_atomic(path, json.dumps(record, indent=1))
        return record


def compute_cell(
    cell: Cell, budget: Budget, device: torch.device | str, progress: bool, stem: str
) -> tuple[dict[str, Any], bytes | None]:
    """Train and evaluate one cell; its record and model file bytes (nothing written to the cache).

    A pure function of (cell, budget), so it runs as well in a Ray worker on another host as here.
    """
    device = torch.device(device)
    if hasattr(cell, "compute"):  # a cell that computes itself (experiment adaptation's)
        return cell.compute(budget, device, progress, stem)
    result = train_cell(cell, budget, device, progress)
    start = time.perf_counter()
    seeds = evaluation_seeds(budget.eval_spills)
    sdf = per_spill_sdf(result.controller, seeds, device=device)
    mean, std = summarize(sdf)
    with tempfile.TemporaryDirectory() as tmp:
        model_path = save_model(
            Path(tmp) / f"{stem}.pt", result.controller, dict(result.provenance, cell=asdict(cell))
        )
        model = model_path.read_bytes()
    record = {
        "cell": asdict(cell),
        "label": METHOD_LABEL[cell.method],
        "key": cell_key(cell, budget),
        "budget": budget.fields_for(cell.method),
        "sdf_mean": mean,
        "sdf_std": std,
        "eval_spills": len(seeds),
        "train_wall_s": round(result.wall_s, 2),
        "eval_wall_s": round(time.perf_counter() - start, 2),
        "validation_sdf": result.provenance.get("validation_sdf"),
        "steps_run": result.provenance.get("steps_run"),
        "parameters": result.controller.parameter_count(),
        "model": f"{stem}.pt",
        "device": str(device),
        "machine": f"{platform.node()} {platform.machine()}",
        "threads": torch.get_num_threads(),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "per_spill_sdf": [round(float(v), 6) for v in sdf],
    }
    return record, model


def _fmt(rec: dict[str, Any] | list[dict[str, Any] | None] | None) -> str:
    """A cell's "mean ± std over spills"; over several seeds the means' mean, the spills' std
    averaged, and the range of the seeds' means."""
    recs = rec if isinstance(rec, list) else [rec]
    done = [r for r in recs if r is not None]
    if not done:
        return "not run"
    mean = sum(r["sdf_mean"] for r in done) / len(done)
    std = sum(r["sdf_std"] for r in done) / len(done)
    text = f"{mean:.3f} ± {std:.3f}"
    if len(recs) > 1:
        lo, hi = min(r["sdf_mean"] for r in done), max(r["sdf_mean"] for r in done)
        of = "" if len(done) == len(recs) else f", {len(done)} of {len(recs)} done"
        text += f" (seeds {lo:.3f}-{hi:.3f}{of})"
    return text


def _seeded(cache: CellCache, cell: Cell) -> list[dict[str, Any] | None]:
    """The cell's records for every training seed of the run (one for unseeded methods)."""
    n = cache.budget.seeds if cell.method in SEEDED else 1
    return [cache.get(replace(cell, seed=seed)) for seed in range(n)]


def _table(title: str, head: str, cols: list[str], rows: list[tuple[str, list[Any]]], note: str) -> str:
    lines = [f"## {title}", "", f"| {head} | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    for label, recs in rows:
        lines.append(f"| {label} | " + " | ".join(r if isinstance(r, str) else _fmt(r) for r in recs) + " |")
    return "\n".join(lines + ["", note, ""])


def _reference(sizes: list[Any], cache: CellCache, clip: float | None = None) -> list[str]:
    seeds = evaluation_seeds(cache.budget.eval_spills)
    mean, std = summarize(oracle_sdf(seeds, clip=clip))
    return [f"{mean:.3f} ± {std:.3f}"] * len(sizes)


def _open_loop(sizes: list[Any], cache: CellCache) -> list[str]:
    from spill_hls.controllers.baselines import OpenLoop

    mean, std = summarize(per_spill_sdf(OpenLoop(), evaluation_seeds(cache.budget.eval_spills)))
    return [f"{mean:.3f} ± {std:.3f}"] * len(sizes)


def _write(
    out: Path, name: str, title: str, md_parts: list[str], cells: list[dict | None], extra: dict[str, Any]
) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    done = [c for c in cells if c is not None]
    walls = ["| cell | SDF | train wall (s) | steps | device | date |", "|---|---|---|---|---|---|"]
    for c in done:
        walls.append(
            f"| {c['label']} {Path(c['model']).stem.rsplit('-', 1)[0]} | {_fmt(c)} | "
            f"{c['train_wall_s']} | {c.get('steps_run') or '-'} | {c['device']} | "
            f"{c['date']} |"
        )
    paper = []
    if name in PAPER:
        cols, rows = PAPER[name]
        paper = [
            "### The paper's values",
            "",
            "| | " + " | ".join(cols) + " |",
            "|---" * (len(cols) + 1) + "|",
            *[f"| {k} | " + " | ".join(v) + " |" for k, v in rows.items()],
            "",
        ]
    md = "\n".join(
        [
            f"# {title}",
            "",
            *md_parts,
            *paper,
            "### Training wall time per cell",
            "",
            *walls,
            "",
            f"{len(done)} of {len(cells)} cells done.",
            "",
        ]
    )
    md_path, json_path = out / f"{name}.md", out / f"{name}.json"
    write_text_atomic(md_path, md)
    slim = [None if c is None else {k: v for k, v in c.items() if k != "per_spill_sdf"} for c in cells]
    write_text_atomic(json_path, json.dumps(dict(extra, experiment=name, cells=slim), indent=1))
    return [md_path, json_path]


def _recipe(budget: Budget) -> str:
    """One line on how the learned rows were trained, for every table's caption."""
    loss = {"sl": "L_SL = mean |I - 1| (the paper's)", "sdf": "1 - mean SDF"}[budget.sl_loss]
    factors = ", x".join(f"{f:g}" for f in budget.obs_factors)
    seeds = (
        "one training seed per cell"
        if budget.seeds == 1
        else f"{budget.seeds} training seeds per GRU/TCN/PID+GD cell (mean over them; the range of "
        f"the seeds' means in brackets)"
    )
    return (
        f"GRU/TCN+SL: backpropagation through the loop on {loss}, Adam lr {budget.sl_lr:g} "
        f"(x sqrt({budget.sl_lr_width} / H) for wider GRUs; {budget.sl_schedule}), "
        f"{budget.sl_steps} steps of {budget.sl_batch} spills at most. Observer: "
        f"{budget.obs_rounds} round(s) of coordinate search (x{factors}) "
        f"on the cell's training spills, from the shipped constants (themselves tuned on the "
        f"1000 training spills). Distilled GRU/TCN: {budget.dist_rounds} DAgger rounds "
        f"x {budget.dist_epochs} epochs from {budget.dist_teacher} (trained on the 1000 training "
        f"spills) on the cell's training spills, fitted on the intensity error the action error "
        f"causes; the TCN reads its previous action beside the error and sees 511 samples. "
        f"{seeds[0].upper() + seeds[1:]}."
    )


def _width(method: str, hidden: int, channels: int) -> int:
    """A cell's network width: the GRU's hidden size, or the TCN's channels (the others ignore it)."""
    return hidden if method.startswith("gru") else channels


def _sizes(quick: bool) -> list[int]:
    return [2, 3] if quick else [10, 100, 1000]


def table1(out: Path, cache: CellCache, quick: bool) -> list[Path]:
    sizes, hidden, channels = _sizes(quick), (8 if quick else 64), (4 if quick else 16)
    rows: list[tuple[str, list[Any]]] = []
    cells: list[dict[str, Any] | None] = []
    for method in ("pid-grid", "pid-gd", "observer", "gru", "tcn", "gru-distill", "tcn-distill"):
        recs = [_seeded(cache, Cell(method, n, hidden=_width(method, hidden, channels))) for n in sizes]
        cells += [r for seeds in recs for r in seeds]
        rows.append((METHOD_LABEL[method], recs))
    rows.append(("Oracle (limit)", _reference(sizes, cache)))
    rows.append(("Open loop", _open_loop(sizes, cache)))
    md = _table(
        "Table 1: sample efficiency",
        "Method",
        [f"{n} spills" for n in sizes],
        rows,
        f"Mean SDF ± std on {cache.budget.eval_spills} evaluation spills; GRU hidden "
        f"{hidden}, TCN {channels} channels, no action clip. {_recipe(cache.budget)}",
    )
    return _write(out, "table1", "Table 1", [md], cells, {"budget": asdict(cache.budget)})


def table2(out: Path, cache: CellCache, quick: bool) -> list[Path]:
    clips, n, hidden = [3.0, 5.0, 10.0], (4 if quick else 100), (8 if quick else 64)
    channels = 4 if quick else 16
    rows: list[tuple[str, list[Any]]] = []
    cells: list[dict[str, Any] | None] = []
    for method in ("pid-grid", "pid-gd", "observer", "gru", "tcn", "gru-distill", "tcn-distill"):
        size = _width(method, hidden, channels)
        recs = [_seeded(cache, Cell(method, n, hidden=size, clip=c)) for c in clips]
        cells += [r for seeds in recs for r in seeds]
        rows.append((METHOD_LABEL[method], recs))
    rows.append(("Oracle (limit)", [_reference([0], cache, c)[0] for c in clips]))
    rows.append(("Open loop", _open_loop(clips, cache)))
    md = _table(
        "Table 2: action clipping",
        "Method",
        [f"{c:g} A" for c in clips],
        rows,
        f"Trained on {n} spills; mean SDF ± std on {cache.budget.eval_spills} "
        f"evaluation spills. {_recipe(cache.budget)}",
    )
    return _write(out, "table2", "Table 2", [md], cells, {"budget": asdict(cache.budget)})


def table3(out: Path, cache: CellCache, quick: bool) -> list[Path]:
    sizes = _sizes(quick)
    hiddens = [4, 8] if quick else [16, 32, 64, 128]
    rows: list[tuple[str, list[Any]]] = []
    cells: list[dict[str, Any] | None] = []
    for method, recipe in (("gru", ""), ("gru-distill", ", distilled")):
        for h in hiddens:
            recs = [_seeded(cache, Cell(method, n, hidden=h)) for n in sizes]
            cells += [r for seeds in recs for r in seeds]
            rows.append((f"{(9 * h * h + 9 * h + 1) / 1000:.2f}K (H={h}){recipe}", recs))
    rows.append(("PID+GS", [cache.get(Cell("pid-grid", n)) or "not run" for n in sizes]))
    rows.append(("Observer", [cache.get(Cell("observer", n)) or "not run" for n in sizes]))
    rows.append(("Oracle (limit)", _reference(sizes, cache)))
    md = _table(
        "Table 3: GRU size",
        "Params",
        [f"{n} spills" for n in sizes],
        rows,
        f"Mean SDF ± std on {cache.budget.eval_spills} evaluation spills. {_recipe(cache.budget)}",
    )
    return _write(out, "table3", "Table 3", [md], cells, {"budget": asdict(cache.budget)})


def figure2(out: Path, cache: CellCache, quick: bool) -> list[Path]:
    from spill_hls.controllers.baselines import OpenLoop
    from spill_hls.training.plots import sdf_scatter

    n, hidden, channels = (4 if quick else 500), (8 if quick else 64), (4 if quick else 16)
    methods = ("pid-grid", "pid-gd", "observer", "gru", "tcn", "gru-distill", "tcn-distill")
    cells = [cache.get(Cell(m, n, hidden=_width(m, hidden, channels))) for m in methods]
    seeds = evaluation_seeds(cache.budget.eval_spills)
    before = per_spill_sdf(OpenLoop(), seeds)
    after = {
        f"{c['label']} ({c['sdf_mean']:.3f})": torch.tensor(c["per_spill_sdf"])
        for c in cells
        if c is not None
    }
    png = sdf_scatter(
        out / "figure2.png", before, after, title=f"Trained on {n} spills, {len(seeds)} evaluation spills"
    )
    return [
        png,
        *_write(
            out,
            "figure2",
            "Figure 2",
            [f"![figure 2]({png.name})", ""],
            cells,
            {"open_loop_sdf_mean": summarize(before)[0]},
        ),
    ]


def figure1(out: Path, cache: CellCache, quick: bool) -> list[Path]:
    from spill_hls.artifact import load_model
    from spill_hls.controllers.baselines import OpenLoop
    from spill_hls.loop import run_loop
    from spill_hls.sim import SpillModel
    from spill_hls.training.plots import spill_traces
    from spill_hls.training.spills import draw

    ctrl = load_model("builtin:gru16")
    spills = draw(evaluation_seeds(1))
    with torch.no_grad():
        raw, corr = run_loop(OpenLoop(), spills), run_loop(ctrl, spills)
    ramp = SpillModel.for_spills(spills).ramp_cycle
    out.mkdir(parents=True, exist_ok=True)
    png = spill_traces(
        out / "figure1.png",
        raw.intensity[0],
        corr.intensity[0],
        corr.action[0],
        corr.current[0],
        ramp,
        SpillConfig().current_max,
        title=f"spill {spills.seeds[0]}: SDF {raw.sdf[0]:.3f} raw, {corr.sdf[0]:.3f} with builtin:gru16",
    )
    info = {
        "experiment": "figure1",
        "seed": spills.seeds[0],
        "model": "builtin:gru16",
        "raw_sdf": float(raw.sdf[0]),
        "corrected_sdf": float(corr.sdf[0]),
    }
    write_text_atomic(out / "figure1.json", json.dumps(info, indent=1))  # whole or not at all (L12)
    write_text_atomic(out / "figure1.md", f"# Figure 1\n\n![figure 1](figure1.png)\n\n{info}\n")
    return [png, out / "figure1.json", out / "figure1.md"]


def robustness(out: Path, cache: CellCache, quick: bool) -> list[Path]:
    """The shipped controllers under model mismatch (spill_hls.training.robustness)."""
    from spill_hls.training.robustness import run_robustness

    return run_robustness(out, cache.budget.eval_spills, device=cache.device, progress=cache.progress)


def adaptation(out: Path, cache: CellCache, quick: bool) -> list[Path]:
    """The observer rebuilt between spills for the identified machine (training.adaptation)."""
    from spill_hls.training.adaptation_report import write_adaptation

    return write_adaptation(out, cache, quick)


EXPERIMENTS: dict[str, Callable[[Path, CellCache, bool], list[Path]]] = {
    "table1": table1,
    "table2": table2,
    "table3": table3,
    "figure1": figure1,
    "figure2": figure2,
    "robustness": robustness,
    "adaptation": adaptation,
}


def run_experiment(
    name: str,
    out: str | Path,
    *,
    quick: bool = False,
    device: torch.device | str = "cpu",
    eval_spills: int | None = None,
    max_cells: int | None = None,
    progress: bool = True,
    force: bool = False,
    ray: str | None = None,
    seeds: int = 1,
) -> list[Path]:
    """Build one experiment in `out` (reusing cached cells); returns the files written.

    ray: None trains the missing cells here, one after another; "" on a local Ray, an address on
    that Ray cluster (spill_hls.training.ray_sweep).
    """
    if name not in EXPERIMENTS:
        raise SpillHlsError(f"unknown experiment {name!r} (known: {', '.join(EXPERIMENTS)})")
    budget = replace(Budget.quick() if quick else Budget(), seeds=seeds)
    if eval_spills is not None:
        if not 1 <= eval_spills <= 1000:
            raise SpillHlsError(f"--eval-spills must be in [1, 1000], got {eval_spills}")
        budget = replace(budget, eval_spills=eval_spills)
    if max_cells is not None and max_cells < 0:
        raise SpillHlsError(f"--max-cells must be >= 0, got {max_cells}")
    root = Path(out)
    if root.exists() and not root.is_dir():
        raise SpillHlsError(f"{root} exists and is not a folder")
    check_experiment_outputs(root, name, force)
    cache = CellCache(root, budget, torch.device(device), progress, max_cells)
    if ray is not None:
        from spill_hls.training.ray_sweep import compute_on_ray, missing_cells

        todo = missing_cells(name, root, budget, quick)
        compute_on_ray(todo if max_cells is None else todo[:max_cells], cache, ray or None, progress=progress)
        cache.max_new = 0  # what Ray did not compute stays "not run"
    written = EXPERIMENTS[name](root, cache, quick)
    if cache.foreign:  # cells other runs were training: wait for them, then write the whole table
        wait_for_locks(cache.foreign)
        cache.foreign.clear()
        written = EXPERIMENTS[name](root, cache, quick)
    return written


def wait_for_locks(locks: set[Path], poll_s: float = 0.5) -> None:
    """Until no run holds these cells' locks (the kernel's flock: a dead holder holds nothing, on
    this host or, on a file system that shares locks, another).

    Says so in one line even under --quiet, so that a quiet run that waits does not look hung."""
    print(f"waiting for {len(locks)} cell(s) other runs are training", file=sys.stderr)
    while any(_held(p) for p in locks):
        time.sleep(poll_s)


def _held(lock: Path) -> bool:
    """Whether a live process holds the cell lock at `lock`."""
    try:
        fd = os.open(lock, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:  # gone: its run finished
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False
