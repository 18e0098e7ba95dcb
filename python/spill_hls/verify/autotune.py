"""Precision autotune: the cheapest design, by the resource estimate, whose emulated closed-loop SDF
loss (float minus fixed, mean over spills) stays within a tolerance, either way (as `verify`'s).

Greedy coordinate descent from a start: the model's own HLS config (NAME.hls.yaml beside it,
what `convert` takes) if it ships one, else a config given, else the converter's defaults
(convert/rules.py). For each tensor class the model's ops take, in turn, drop fraction bits while
the loss holds, then halve the activation tables while it holds (down to rules.min_table_size).
Integer bits, modes, table ranges and the start's per-layer settings stay the start's;
accumulators stay exact (derived from their operands, so they shrink with them). Each
trial is one IR and one emulated closed loop, seconds rather than a compile. Tuning runs on
validation spills, never on the evaluation set.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from spill_hls.artifact import load_model
from spill_hls.controllers import TorchController
from spill_hls.controllers.base import spill_config_of
from spill_hls.convert.api import model_hls_config
from spill_hls.convert.frontend import build_ir
from spill_hls.convert.precision import HLSConfig, config_from_dict, load_config
from spill_hls.convert.rules import DEFAULT_PRECISION, class_precision, min_table_size
from spill_hls.convert.yaml_input import read_yaml
from spill_hls.estimate.estimate import estimate
from spill_hls.ir import IR, OPS, Precision
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch
from spill_hls.sim.sets import validation_seeds
from spill_hls.verify.emulator import EmulatedController


def start(cls: str, base: HLSConfig | None = None) -> Precision:
    """A class's starting precision: the start config's (model level), else the converter's own
    (rules.class_precision of its default)."""
    if base is None:
        return class_precision(cls, DEFAULT_PRECISION)
    return base.precision_for(None, cls)


def classes(ir: IR) -> list[str]:
    """The classes to tune, in search order: those the IR's ops take (accumulators stay exact, so
    they follow their operands), then the input and the output."""
    found = [c for ly in ir.layers for c in OPS[ly.op].CLASSES if c != "accum"]
    return [*dict.fromkeys(found), "input", "output"]


@dataclass
class Design:
    frac: dict[str, int]
    tables: dict[str, int]
    #: the start config as written (hls4ml-shaped; empty: the converter's defaults): what the
    #: search does not change (per-layer settings, table ranges, part, clock) comes from it
    base: dict[str, Any] = field(default_factory=dict)

    def config(self) -> dict[str, Any]:
        """The converter's hls4ml-shaped config of this design (integer bits, modes and all else:
        the start's)."""
        base = config_from_dict(self.base) if self.base else None
        prec = {}
        for c, f in self.frac.items():
            s = start(c, base)
            prec[c] = str(
                Precision.of(s.signed, s.integer + f, s.integer, s.quant, s.overflow, family=s.family)
            )
        out = copy.deepcopy(self.base)
        model: dict[str, Any] = out.setdefault("Model", {})
        given = model.get("Precision")
        if isinstance(given, dict):  # classes the search leaves (a default, say) stay
            prec = {**given, **prec}
        elif isinstance(given, str):
            prec = {"default": given, **prec}
        model["Precision"] = prec
        if self.tables:
            tables = model.get("Tables") or {}
            model["Tables"] = {fn: {**tables.get(fn, {}), "Size": n} for fn, n in self.tables.items()}
        return out


@dataclass
class Trial:
    change: str
    design: Design
    cost: float
    resources: dict[str, int]
    loss_mean: float
    loss_max: float
    accepted: bool


@dataclass
class TuneResult:
    best: Design
    trials: list[Trial] = field(default_factory=list)
    tolerance: float = 0.0
    spills: int = 0

    def table(self) -> str:
        rows = [
            "| # | change | DSP | LUT | FF | BRAM | cost (sum of shares) | SDF loss mean | worst | kept |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for i, t in enumerate(self.trials):
            r = t.resources
            rows.append(
                f"| {i} | {t.change} | {r['dsp']} | {r['lut']} | {r['ff']} | {r['bram']} | "
                f"{t.cost:.4f} | {t.loss_mean:+.5f} | {t.loss_max:+.5f} | "
                f"{'yes' if t.accepted else 'no'} |"
            )
        return "\n".join(rows)

    def yaml(self) -> str:
        head = (
            f"# spill-hls autotune: the cheapest design tried whose mean SDF loss over {self.spills} "
            f"validation spills is within +-{self.tolerance:g}\n"
        )
        return head + yaml.safe_dump(self.best.config(), sort_keys=False)


class _Evaluator:
    def __init__(self, controller: TorchController, name: str, spills: int, threads: int) -> None:
        self.controller, self.name, self.threads = controller, name, threads
        # a model-based controller is tuned on the machine it was built for
        self.batch = SpillBatch.draw(validation_seeds(spills), spill_config_of(controller))
        with torch.no_grad():
            self.sdf_float = run_loop(controller, self.batch).sdf.double().numpy()

    def __call__(self, change: str, d: Design, tolerance: float, best_cost: float | None) -> Trial:
        ir = build_ir(self.controller, config_from_dict(d.config()), self.name, {})
        est = estimate(ir)
        cost = float(sum(est.share.values()))
        res = {"dsp": est.dsp, "lut": est.lut, "ff": est.ff, "bram": est.bram}
        with torch.no_grad():
            emu = EmulatedController(ir, threads=self.threads)
            sdf_fixed = run_loop(emu, self.batch).sdf.double().numpy()
        loss = self.sdf_float - sdf_fixed
        ok = abs(float(loss.mean())) <= tolerance and (best_cost is None or cost <= best_cost)
        return Trial(change, copy.deepcopy(d), cost, res, float(loss.mean()), float(np.max(loss)), ok)


def start_config(model: str, config: str | Path | None = None) -> tuple[dict[str, Any], str]:
    """The config a search starts from, as written, and its name: `config`, else the model's own
    NAME.hls.yaml, else ({}, "converter defaults")."""
    path = Path(config) if config is not None else model_hls_config(model)
    if path is None:
        return {}, "converter defaults"
    load_config(path)  # validated: a bad file is one line, before any search
    raw = read_yaml(path)
    return (raw if isinstance(raw, dict) else {}), path.name


def autotune(
    model: str,
    tolerance: float = 0.002,
    spills: int = 200,
    step: int = 2,
    min_frac: int = 2,
    threads: int = 1,
    progress: bool = False,
    config: str | Path | None = None,
) -> TuneResult:
    """Search per-class fraction bits and table sizes of `model` (a model.pt or builtin:NAME),
    from `start_config(model, config)`."""
    controller = load_model(model).eval()
    raw, name = start_config(model, config)
    base_cfg = config_from_dict(raw) if raw else HLSConfig()
    base = build_ir(controller, base_cfg, "autotune", {})
    design = Design(
        {c: start(c, base_cfg if raw else None).frac for c in classes(base)},
        {t.function: t.size for t in base.tables},
        raw,
    )
    table_min = {t.function: min_table_size(t.range) for t in base.tables}
    ev = _Evaluator(controller, "autotune", spills, threads)
    result = TuneResult(design, tolerance=tolerance, spills=spills)

    def log(t: Trial) -> None:
        result.trials.append(t)
        if progress:
            print(
                f"  {len(result.trials) - 1:3d} {t.change:28s} cost {t.cost:.4f} loss {t.loss_mean:+.5f} "
                f"{'kept' if t.accepted else '-'}",
                flush=True,
            )

    first = ev(f"start ({name})", design, float("inf"), None)
    first.accepted = True
    log(first)
    best_cost = first.cost
    for cls in design.frac:
        while design.frac[cls] - step >= min_frac:
            trial = copy.deepcopy(design)
            trial.frac[cls] -= step
            t = ev(f"{cls} frac {design.frac[cls]} -> {trial.frac[cls]}", trial, tolerance, best_cost)
            log(t)
            if not t.accepted:
                break
            design, best_cost = trial, t.cost
    for fn in list(design.tables):
        while design.tables[fn] // 2 >= table_min[fn]:
            trial = copy.deepcopy(design)
            trial.tables[fn] //= 2
            t = ev(f"{fn} table {design.tables[fn]} -> {trial.tables[fn]}", trial, tolerance, best_cost)
            log(t)
            if not t.accepted:
                break
            design, best_cost = trial, t.cost
    result.best = design
    return result
