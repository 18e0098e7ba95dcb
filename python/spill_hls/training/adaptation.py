"""`experiment adaptation`: the fixed observer kept matched to a machine by identification between
spills, spill after spill, beside the controllers that do not adapt.

For each machine (the robustness study's listed mismatch cases, and machines drawn from a
stated prior): the first `safe_spills` spills run under the PID; before each later spill the
machine is identified from the PID's spills logged so far (at most the last `window`) whenever
there is a new one. Where the latency's posterior reaches `confident`, the fixed observer is
rebuilt for the machine with the tuned constants of builtin:observer and runs from then on;
otherwise the PID runs one more spill, which joins the identification (a latency one cycle off
costs more than the PID: on the slow-share x1.3 machine, latency 1 at posterior 0.78 gave 0.14
against the PID's 0.77). A deployed observer whose spills' running mean falls `revert_margin`
below the PID's mean spill is withdrawn: the PID runs again and the next identification leaves
its latency out (the unmodelled 90 Hz line made the scan choose latency 6: 0.03); with every
latency withdrawn, the PID stays. Spills the adapted observer
ran are logged but not identified from: on them the latency scan goes wrong (measured on the
nominal machine: from spills 1-4, three of them the observer's, latency 1 instead of 2 and an
SDF of 0.12), since its actions follow the disturbance it predicts; bench/results/adaptation.md.
At each spill index of the schedule, the controller that ran the spill is scored on the
machine's evaluation spills, beside the PID, the nominal observer, the in-spill adaptive
observer (builtin:observer-adaptive-lines, not deployable) and the observer built for the true
machine (the matched ceiling). One machine is one cell of the cache.
"""

from __future__ import annotations

import hashlib
import json
import math
import platform
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import torch

from spill_hls import __version__
from spill_hls.sim.config import SpillConfig
from spill_hls.sim.plant import plant_label
from spill_hls.sim.sets import adaptation_seeds, evaluation_seeds

#: the listed mismatch cases: those of the robustness study (training/robustness.py)
PID, NOMINAL, ADAPTIVE = "builtin:pid", "builtin:observer", "builtin:observer-adaptive-lines"


@dataclass(frozen=True)
class MachinePrior:
    """The prior the random machines are drawn from: latency uniform in [1, 4] cycles; screening
    cutoff, slow share and slow time factors U(0.7, 1.3); ripple scale U(0.6, 1.6); mains offset
    U(-0.5, 0.5) Hz; 0, 1 or 2 extra lines, each U(20, 400) Hz at least 5 Hz from a harmonic, of
    amplitude U(0.1, 0.6) A (the issue states no amplitude; this is 10-60 % of the 180 Hz line's)."""

    latency: tuple[int, int] = (1, 4)
    factor: tuple[float, float] = (0.7, 1.3)
    ripple: tuple[float, float] = (0.6, 1.6)
    mains_hz: float = 0.5
    max_lines: int = 2
    line_hz: tuple[float, float] = (20.0, 400.0)
    line_amp: tuple[float, float] = (0.1, 0.6)
    seed: int = 20261225

    def draw(self, index: int, base: SpillConfig | None = None) -> SpillConfig:
        """Random machine number `index` (a pure function of the prior and the index)."""
        base = base or SpillConfig()
        rng = np.random.default_rng([self.seed, index])
        lo, hi = self.factor
        f = rng.uniform(lo, hi, 3)
        offset = rng.uniform(-self.mains_hz, self.mains_hz)
        ratio = (base.mains_freq + offset) / base.mains_freq
        lines: list[float] = []
        for _ in range(int(rng.integers(0, self.max_lines + 1))):
            while True:
                freq = float(rng.uniform(*self.line_hz))
                if all(abs(freq - h * ratio) >= 5.0 for h in base.harmonics) and all(
                    abs(freq - g) >= 5.0 for g in lines
                ):
                    break
            lines.append(round(freq, 3))
        amps = tuple(round(float(a), 4) for a in rng.uniform(*self.line_amp, len(lines)))
        return replace(
            base,
            latency=int(rng.integers(self.latency[0], self.latency[1] + 1)),
            f_screen=base.f_screen * float(f[0]),
            slow_fraction=min(1.0, base.slow_fraction * float(f[1])),
            slow_mean=base.slow_mean * float(f[2]),
            ripple_amp=base.ripple_amp * float(rng.uniform(*self.ripple)),
            mains_freq=base.mains_freq + offset,
            harmonics=tuple(h * ratio for h in base.harmonics),
            extra_lines=tuple(lines),
            extra_amps=amps,
        )


@dataclass(frozen=True)
class AdaptationCell:
    """One machine's loop across spills: a cell of the experiment cache."""

    label: str  #: the case's label, or "random-NN"
    machine: dict[str, Any]  #: the true machine (SpillConfig.to_dict(), tuples as lists)
    index: int  #: the machine's number (its own spills: sim.sets.adaptation_seeds)
    schedule: tuple[int, ...] = (1, 2, 3, 5, 10, 20, 50)
    safe_spills: int = 3
    window: int = 10
    max_lines: int = 2
    confident: float = 0.9  #: the latency posterior at which the rebuilt observer replaces the PID
    #: a deployed observer whose spills' mean falls this far below the PID's mean spill is withdrawn
    revert_margin: float = 0.2

    @property
    def name(self) -> str:
        slug = "".join(c if c.isalnum() else "-" for c in self.label.lower()).strip("-")
        return f"adaptation-{slug}"

    def config(self) -> SpillConfig:
        return SpillConfig(**self.machine)

    def key_parts(self, budget: Any) -> dict[str, Any]:
        """What determines the cell's result (experiments.cell_key digests it)."""
        from spill_hls.artifact import resolve_model_path

        models = {
            m: hashlib.sha256(resolve_model_path(m).read_bytes()).hexdigest()
            for m in (PID, NOMINAL, ADAPTIVE)
        }
        return {"cell": asdict(self), "eval_spills": budget.eval_spills, "models": models}

    def compute(
        self, budget: Any, device: torch.device, progress: bool, stem: str
    ) -> tuple[dict[str, Any], None]:
        return run_machine(self, budget.eval_spills, device=device, progress=progress), None


def machine_dict(cfg: SpillConfig) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in cfg.to_dict().items()}


def _controller(name: str) -> Any:
    from spill_hls.artifact import load_model_with_payload
    from spill_hls.controllers.observer import lift_strict

    return lift_strict(load_model_with_payload(name)[0])


def _observer_for(cfg: SpillConfig) -> Any:
    from spill_hls.controllers.observer import HarmonicObserver, observer_machine

    nominal = _controller(NOMINAL)
    obs = HarmonicObserver(observer_machine(cfg, nominal.config), nominal.params, clip=nominal.clip)
    obs.strict = False
    return obs


def run_machine(
    cell: AdaptationCell, eval_spills: int, *, device: Any = "cpu", progress: bool = False
) -> dict[str, Any]:
    """The loop across spills on one machine, and the baselines on its evaluation spills."""
    from spill_hls.identify.machine import LATENCIES, identify_machine
    from spill_hls.loop import run_loop
    from spill_hls.training.common import tune_threads
    from spill_hls.training.evaluate import batch_sdf
    from spill_hls.training.spills import draw

    tune_threads()
    t0 = time.perf_counter()
    true = cell.config()
    params = _controller(NOMINAL).params
    eval_batch = draw(evaluation_seeds(eval_spills), true, device=device)

    def score(controller: Any) -> list[float]:
        return [round(float(v), 6) for v in batch_sdf(controller, eval_batch)]

    last = max(cell.schedule)
    seeds = adaptation_seeds(cell.index, last)
    logged_s: list[np.ndarray] = []
    logged_a: list[np.ndarray] = []
    pid = _controller(PID)
    controller, built_for = pid, "PID (safe start)"
    steps: list[dict[str, Any]] = []
    id_wall = 0.0
    identified_from = 0  # PID spills behind the last identification
    found: dict[str, float] = {}
    posterior = 0.0
    pid_delivered: list[float] = []
    deployed: list[float] = []  # the deployed observer's spills
    failed: list[int] = []  # latencies whose observer was withdrawn
    reverted: list[int] = []  # the spills after which it was
    scored: dict[str, list[float]] = {}  # the same controller is scored once
    for i in range(1, last + 1):
        if (
            i > cell.safe_spills
            and controller is pid
            and len(logged_s) != identified_from
            and len(failed) < len(LATENCIES)  # every latency withdrawn: the PID stays
        ):
            s, a = np.stack(logged_s[-cell.window :]), np.stack(logged_a[-cell.window :])
            t_id = time.perf_counter()
            ident = identify_machine(
                s, a, SpillConfig(), params, max_lines=cell.max_lines, exclude_latencies=tuple(failed)
            )
            id_wall += time.perf_counter() - t_id
            found = {k: round(v.value, 6) for k, v in ident.estimates.items()}
            posterior = ident.latency_posterior[ident.machine.latency]
            identified_from = len(logged_s)
            if posterior >= cell.confident:
                controller, built_for = _observer_for(ident.machine), plant_label(ident.machine)
            else:
                built_for = f"PID (latency {ident.machine.latency} at posterior {posterior:.2f} only)"
        with torch.no_grad():
            res = run_loop(controller, draw([seeds[i - 1]], true, device=device))
        delivered = float(res.sdf[0])
        ran, ran_label = controller, built_for  # what ran this spill (the record's, below)
        if controller is pid:  # the PID's spills are the ones identified from
            logged_s.append(res.intensity[0].double().cpu().numpy())
            logged_a.append(res.action[0].double().cpu().numpy())
            pid_delivered.append(delivered)
        else:
            deployed.append(delivered)
        if (
            controller is not pid
            and float(np.mean(deployed)) < float(np.mean(pid_delivered)) - cell.revert_margin
        ):
            # the observer's spills so far are far worse than the PID's (a running mean: one bad
            # spill of a good observer is no evidence): its latency is taken as wrong, the PID runs
            # again and the next identification leaves that latency out
            deployed = []
            failed.append(int(found["latency"]))
            reverted.append(i)
            controller, built_for = pid, f"PID (the observer for latency {failed[-1]} withdrawn)"
        if i in cell.schedule:
            key = "PID" if ran is pid else ran_label
            if key not in scored:
                scored[key] = score(ran)
            sdf = scored[key]
            step: dict[str, Any] = {
                "spill": i,
                "controller": ran_label,
                "sdf_mean": round(float(np.mean(sdf)), 6),
                "sdf_std": round(float(np.std(sdf)), 6),
                "delivered_sdf": round(delivered, 6),
            }
            if found:
                step["identified_from"] = min(identified_from, cell.window)
                step["identified"] = found
                step["latency_posterior"] = round(posterior, 4)
                step["latency_correct"] = int(found["latency"]) == true.latency
                step["deployed"] = ran is not pid
            steps.append(step)
            if progress:
                what = "PID" if ran is pid else f"observer for latency {int(found['latency'])}"
                print(f"  {cell.label} spill {i}: SDF {step['sdf_mean']:.3f} ({what})", flush=True)
    baselines = {
        "pid": scored.get("PID") or score(pid),
        "nominal_observer": score(_controller(NOMINAL)),
        "adaptive_observer": score(_controller(ADAPTIVE)),
        "matched_observer": score(_observer_for(true)),
    }
    return {
        "cell": asdict(cell),
        "label": cell.label,
        "machine_label": plant_label(true),
        "steps": steps,
        "baselines": {
            k: {"sdf_mean": round(float(np.mean(v)), 6), "sdf_std": round(float(np.std(v)), 6)}
            for k, v in baselines.items()
        },
        "sdf_mean": steps[-1]["sdf_mean"],
        "eval_spills": eval_spills,
        "identify_wall_s": round(id_wall, 2),
        "withdrawn_latencies": failed,
        "withdrawn_after_spills": reverted,
        "wall_s": round(time.perf_counter() - t0, 2),
        "machine": f"{platform.node()} {platform.machine()}",
        "threads": torch.get_num_threads(),
        "version": __version__,
    }


@dataclass(frozen=True)
class AdaptationPlan:
    """The cells of one run: the listed cases and `machines` random machines."""

    machines: int = 50
    schedule: tuple[int, ...] = (1, 2, 3, 5, 10, 20, 50)
    cases: tuple[str, ...] | None = None  #: None: every listed case
    prior: MachinePrior = field(default_factory=MachinePrior)
    safe_spills: int = 3

    def cells(self) -> list[AdaptationCell]:
        from spill_hls.training.robustness import CASES

        base = SpillConfig()
        out = []
        for n, (label, change) in enumerate(CASES):
            if self.cases is None or label in self.cases:
                cell = AdaptationCell(
                    label, machine_dict(change(base)), 900 + n, self.schedule, self.safe_spills
                )
                out.append(cell)
        width = max(2, int(math.log10(max(self.machines, 1))) + 1)
        for m in range(self.machines):
            out.append(
                AdaptationCell(
                    f"random-{m:0{width}d}",
                    machine_dict(self.prior.draw(m, base)),
                    m,
                    self.schedule,
                    self.safe_spills,
                )
            )
        return out


def summary_rows(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Per spill index, the mean SDF over the records (adapted, and each baseline)."""
    if not records:
        return {}
    schedule = [s["spill"] for s in records[0]["steps"]]
    adapted = {
        i: float(np.mean([r["steps"][k]["sdf_mean"] for r in records])) for k, i in enumerate(schedule)
    }
    base = {
        b: float(np.mean([r["baselines"][b]["sdf_mean"] for r in records])) for b in records[0]["baselines"]
    }
    lat = [s["latency_correct"] for r in records for s in r["steps"] if "latency_correct" in s]
    return {"adapted": adapted, "baselines": base, "latency_correct": float(np.mean(lat)) if lat else None}


def json_default(o: Any) -> Any:
    return list(o) if isinstance(o, tuple) else str(o)


def dumps(obj: Any) -> str:
    return json.dumps(obj, indent=1, default=json_default)
