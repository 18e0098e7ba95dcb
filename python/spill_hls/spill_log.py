"""Recorded spills on disk: an HDF5 spill log, written, appended to and read by the project.

Layout (format "spill-hls spill log", version 1; docs/spill-log.md has the full table):
the file's attributes hold the format, its version, the sample period (s), the ticks per spill
and the units of each trace; group `spills/NNNNNN` holds one spill: datasets `intensity` (the
monitor reading, normalised: 1 is the nominal rate), `action` (the controller's output a_k, A)
and `current` (the commanded quadrupole current, A), each one value per tick, and attributes
spill_id, seed (-1 if the spill is not a simulated one), time (UTC, ISO 8601), controller and
assumed_config (the SpillConfig the controller was built for, as JSON). An open-loop spill
(or one imported from a text file) has an action of zeros and `open_loop` set.

Appending adds groups and never touches those already in the file.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from spill_hls.errors import SpillHlsError
from spill_hls.outputs import atomic_path
from spill_hls.sim.config import SpillConfig

LOG_FORMAT = "spill-hls spill log"
LOG_VERSION = 1
UNITS = {"intensity": "R_nom", "action": "A", "current": "A"}
TRACES = tuple(UNITS)
#: a log holds at most this many spills (a bound before any allocation)
MAX_SPILLS = 100_000


@dataclass(frozen=True)
class LoggedSpill:
    """One recorded spill: per-tick traces (T,) float64 and where it came from."""

    intensity: np.ndarray
    action: np.ndarray
    current: np.ndarray
    controller: str
    assumed: SpillConfig
    open_loop: bool = False
    seed: int = -1
    spill_id: int = -1
    time: str = ""


@dataclass(frozen=True)
class SpillLog:
    """The spills of one log file, in spill-id order, and its sample period and ticks."""

    spills: list[LoggedSpill]
    sample_period: float
    cycles: int

    def traces(self, name: str) -> np.ndarray:
        """One trace of every spill, (K, T)."""
        return np.stack([getattr(s, name) for s in self.spills])


def _h5py() -> Any:
    try:
        import h5py
    except ImportError:  # pragma: no cover - h5py is a dependency
        raise SpillHlsError("spill logs need h5py: pip install h5py") from None
    return h5py


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _config_json(cfg: SpillConfig) -> str:
    return json.dumps({k: list(v) if isinstance(v, tuple) else v for k, v in cfg.to_dict().items()})


def write_spills(
    path: str | Path, spills: Sequence[LoggedSpill], *, append: bool, force: bool = False
) -> list[int]:
    """Write `spills` to a new log (or one `force` replaces), or append them to an existing log
    (`append`); returns their spill ids. Appending checks the file first and refuses a log of
    another sample period, length or units."""
    h5py = _h5py()
    p = Path(path)
    if not spills:
        raise SpillHlsError("no spills to write")
    cycles = {s.intensity.shape[0] for s in spills} | {s.assumed.cycles for s in spills}
    periods = {s.assumed.dt for s in spills}
    if len(cycles) != 1 or len(periods) != 1:
        raise SpillHlsError("the spills to log differ in their length or sample period")
    (t,), (dt,) = cycles, periods
    if p.is_symlink():
        raise SpillHlsError(f"{p} is a symbolic link; name the file itself")
    if append and p.exists():
        log = read_log(p)  # refuses a broken or foreign file before anything is written
        if log.cycles != t or log.sample_period != dt:
            raise SpillHlsError(
                f"{p}: its spills have {log.cycles} ticks of {log.sample_period:g} s, these {t} of {dt:g} s"
            )
        first = max((s.spill_id for s in log.spills), default=-1) + 1
        mode = "a"
    else:
        if p.exists() and not force:
            raise SpillHlsError(f"{p} exists; pass --append to add spills or --force to replace it")
        first, mode = 0, "w"
    ids = list(range(first, first + len(spills)))
    with atomic_path(p) as tmp:  # a new log, or a copy of the old one with the spills added, renamed
        if mode == "a":  # into place: an interrupt or a bad spill leaves the old log whole (L12)
            shutil.copyfile(p, tmp)
        _write(h5py, tmp, mode, ids, spills, t, dt)
    return ids


def _write(
    h5py: Any, path: Path, mode: str, ids: list[int], spills: Sequence[LoggedSpill], t: int, dt: float
) -> None:
    """Write (mode "w") or add to (mode "a") the log file at `path`: the spills under `ids`."""
    with h5py.File(path, mode) as f:
        if mode == "w":
            f.attrs.update({"format": LOG_FORMAT, "version": LOG_VERSION, "sample_period_s": dt, "cycles": t})
            for name, unit in UNITS.items():
                f.attrs[f"units_{name}"] = unit
        group = f.require_group("spills")
        for sid, s in zip(ids, spills, strict=True):
            g = group.create_group(f"{sid:06d}")
            for name in TRACES:
                data = np.asarray(getattr(s, name), dtype=np.float64)
                if data.shape != (t,) or not np.isfinite(data).all():
                    raise SpillHlsError(f"spill {sid}: {name} must be {t} finite values")
                g.create_dataset(name, data=data).attrs["units"] = UNITS[name]
            g.attrs.update(
                {
                    "spill_id": sid,
                    "seed": int(s.seed),
                    "time": s.time or _now(),
                    "controller": s.controller,
                    "open_loop": bool(s.open_loop),
                    "assumed_config": _config_json(s.assumed),
                }
            )


def _attr(obj: Any, name: str, where: str) -> Any:
    if name not in obj.attrs:
        raise SpillHlsError(f"{where}: attribute {name!r} missing")
    value = obj.attrs[name]
    return value.decode() if isinstance(value, bytes) else value


def read_log(path: str | Path) -> SpillLog:
    """Every spill of a log; a truncated, mislabelled or mixed-unit file is one line naming what
    is wrong."""
    h5py = _h5py()
    p = Path(path)
    if not p.is_file():
        raise SpillHlsError(f"{p}: no such spill log")
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise SpillHlsError(f"{p}: not an HDF5 spill log ({exc})") from None
    with f:
        if f.attrs.get("format") != LOG_FORMAT:
            raise SpillHlsError(f"{p}: not a spill log (no format attribute {LOG_FORMAT!r})")
        version = f.attrs.get("version")
        if version != LOG_VERSION:
            shown = version.item() if hasattr(version, "item") else version
            raise SpillHlsError(f"{p}: spill log version {shown!r}, this spill-hls reads {LOG_VERSION}")
        dt = float(_attr(f, "sample_period_s", str(p)))
        t = int(_attr(f, "cycles", str(p)))
        for name, unit in UNITS.items():
            if _attr(f, f"units_{name}", str(p)) != unit:
                raise SpillHlsError(f"{p}: {name} in {f.attrs[f'units_{name}']!r}, expected {unit!r}")
        group = f.get("spills")
        if group is None or len(group) == 0:
            raise SpillHlsError(f"{p}: no spills")
        if len(group) > MAX_SPILLS:
            raise SpillHlsError(f"{p}: {len(group)} spills, more than {MAX_SPILLS}")
        spills = []
        for key in sorted(group):
            g, where = group[key], f"{p}: spill {key}"
            traces = {}
            for name in TRACES:
                if name not in g:
                    raise SpillHlsError(f"{where}: no {name} trace")
                d = g[name]
                if d.attrs.get("units") != UNITS[name]:
                    raise SpillHlsError(
                        f"{where}: {name} in {d.attrs.get('units')!r}, the file says {UNITS[name]!r}"
                    )
                if d.shape != (t,):
                    raise SpillHlsError(f"{where}: {name} has {d.shape} values, the file says {t} ticks")
                traces[name] = np.asarray(d[()], dtype=np.float64)
                if not np.isfinite(traces[name]).all():
                    raise SpillHlsError(f"{where}: {name} holds a value that is not finite")
            try:
                assumed = SpillConfig(**json.loads(_attr(g, "assumed_config", where)))
            except (TypeError, ValueError) as exc:
                raise SpillHlsError(f"{where}: assumed_config: {exc}") from None
            if assumed.dt != dt or assumed.cycles != t:
                raise SpillHlsError(f"{where}: its assumed_config has another sample period or length")
            spills.append(
                LoggedSpill(
                    **traces,
                    controller=str(_attr(g, "controller", where)),
                    assumed=assumed,
                    open_loop=bool(_attr(g, "open_loop", where)),
                    seed=int(_attr(g, "seed", where)),
                    spill_id=int(_attr(g, "spill_id", where)),
                    time=str(_attr(g, "time", where)),
                )
            )
    return SpillLog(spills, dt, t)


def spills_from_loop(
    result: Any, seeds: Sequence[int], controller: str, assumed: SpillConfig, open_loop: bool
) -> list[LoggedSpill]:
    """The spills of a closed-loop run (`loop.LoopResult`) as log entries."""
    s, a, c = (
        np.asarray(x.detach().double().cpu()) for x in (result.intensity, result.action, result.current)
    )
    return [
        LoggedSpill(s[i], a[i], c[i], controller, assumed, open_loop=open_loop, seed=int(seed))
        for i, seed in enumerate(seeds)
    ]


def spill_from_text(path: str | Path, cfg: SpillConfig | None = None) -> LoggedSpill:
    """A two-column text spill (time in ms, protons per pulse, as the Mu2e reference spills),
    binned at the sample period and normalised to its mean, as an open-loop log entry."""
    from spill_hls.sim.reference import load_reference

    cfg = cfg or SpillConfig()
    try:
        binned = load_reference(path, bin_s=cfg.dt)
    except (OSError, ValueError) as exc:
        raise SpillHlsError(str(exc)) from None
    if binned.size < cfg.cycles:
        raise SpillHlsError(f"{path}: {binned.size} bins of {cfg.dt:g} s, a spill has {cfg.cycles}")
    trace = binned[: cfg.cycles] / binned[: cfg.cycles].mean()
    zeros = np.zeros(cfg.cycles)
    return LoggedSpill(trace, zeros, zeros.copy(), f"text:{Path(path).name}", cfg, open_loop=True)
