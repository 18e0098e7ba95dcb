"""adaptation.md / .json / .png from the cells of `experiment adaptation` (training.adaptation)."""

from __future__ import annotations

import datetime as _dt
import json
import platform
from pathlib import Path
from typing import Any

import torch

from spill_hls.outputs import save_figure, write_text_atomic
from spill_hls.training.adaptation import AdaptationPlan, json_default, summary_rows

BASELINES = (
    ("pid", "PID"),
    ("nominal_observer", "nominal observer"),
    ("adaptive_observer", "in-spill adaptive observer"),
    ("matched_observer", "matched observer"),
)


def plan_for(quick: bool) -> AdaptationPlan:
    """The full plan (every listed case, 50 random machines), or --quick's (one case, spills 1
    and 2: about half a minute)."""
    if quick:
        return AdaptationPlan(
            machines=0, schedule=(1, 2), cases=("latency 3 cycles (2 assumed)",), safe_spills=1
        )
    return AdaptationPlan()


def _row(label: str, rec: dict[str, Any]) -> str:
    steps = " | ".join(f"{s['sdf_mean']:.3f}" for s in rec["steps"])
    base = " | ".join(f"{rec['baselines'][k]['sdf_mean']:.3f}" for k, _ in BASELINES)
    return f"| {label} | {steps} | {base} |"


def _plot(path: Path, schedule: list[int], summary: dict[str, Any], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(schedule, [summary["adapted"][i] for i in schedule], "o-", label="identified, rebuilt, reloaded")
    for (key, name), style in zip(BASELINES, (":", "--", "-.", "-"), strict=True):
        ax.axhline(summary["baselines"][key], ls=style, color="grey" if key == "pid" else None, label=name)
    ax.set_xscale("log")
    ax.set_xticks(schedule, [str(i) for i in schedule])
    ax.set_xlabel("spill index")
    ax.set_ylabel("mean SDF")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


def write_adaptation(out: Path, cache: Any, quick: bool) -> list[Path]:
    """Compute (or read) every cell of the plan, then write what is done."""
    plan = plan_for(quick)
    cells = plan.cells()
    records: dict[str, dict[str, Any]] = {}
    for cell in cells:
        rec = cache.get(cell)
        if rec is not None:
            records[cell.label] = rec
    schedule = list(plan.schedule)
    cases = [c for c in cells if not c.label.startswith("random-")]
    randoms = [records[c.label] for c in cells if c.label.startswith("random-") and c.label in records]
    head = " | ".join(f"spill {i}" for i in schedule) + " | " + " | ".join(n for _, n in BASELINES)
    rule = "|---" * (1 + len(schedule) + len(BASELINES)) + "|"
    lines = [
        "# Adaptation between spills",
        "",
        f"Mean SDF on {cache.budget.eval_spills} evaluation spills of each machine, of the "
        "controller that ran that spill. Spills 1-3 run under the PID; before each later spill "
        "with a new PID spill logged, the machine is identified from the PID's spills, and the "
        "fixed observer rebuilt for it with builtin:observer's tuned constants (`spill-hls "
        "identify`, `train observer --machine`) replaces the PID once the latency's posterior "
        "reaches 0.9; an observer whose spills fall 0.2 below the PID's is withdrawn and its "
        "latency left out (training/adaptation.py). The other columns do not adapt: the PID, "
        "builtin:observer (nominal), builtin:observer-adaptive-lines (in-spill hypotheses; not "
        "deployable), and the observer built for the true machine (the matched ceiling).",
        "",
        f"| case | {head} |",
        rule,
    ]
    for c in cases:
        if c.label in records:
            lines.append(_row(c.label, records[c.label]))
        else:
            lines.append(f"| {c.label} | not run |")
    summary = summary_rows(randoms)
    n_random = plan.machines
    if randoms:
        mean_steps = " | ".join(f"{summary['adapted'][i]:.3f}" for i in schedule)
        mean_base = " | ".join(f"{summary['baselines'][k]:.3f}" for k, _ in BASELINES)
        lines.append(f"| **{len(randoms)} random machines, mean** | {mean_steps} | {mean_base} |")
        below = [
            r["label"]
            for r in randoms
            if min(s["sdf_mean"] for s in r["steps"]) < r["baselines"]["pid"]["sdf_mean"] - 1e-9
        ]
        lines += [
            "",
            f"Random machines done: {len(randoms)} of {n_random} (prior: training/adaptation.py "
            f"MachinePrior). Latency identified correctly at {100 * summary['latency_correct']:.1f} % "
            "of the identifications; machines below the PID at some spill index: "
            f"{', '.join(below) if below else 'none'}.",
        ]
    else:
        lines += ["", f"Random machines done: 0 of {n_random}."]
    walls = [r["wall_s"] for r in records.values()]
    lines += [
        "",
        f"{len(records)} of {len(cells)} cells done; {sum(walls):.0f} s of cell time "
        f"({platform.machine()}, torch {torch.__version__}, "
        f"{_dt.date.today().isoformat()}).",
        "",
    ]
    out.mkdir(parents=True, exist_ok=True)
    md, js, png = out / "adaptation.md", out / "adaptation.json", out / "adaptation.png"
    write_text_atomic(md, "\n".join(lines))
    doc = {
        "experiment": "adaptation",
        "schedule": schedule,
        "eval_spills": cache.budget.eval_spills,
        "summary_random": summary,
        "records": records,
    }
    write_text_atomic(js, json.dumps(doc, indent=1, default=json_default))
    written = [md, js]
    if randoms:
        _plot(png, schedule, summary, f"{len(randoms)} random machines")
        written.append(png)
    elif records:
        first = next(iter(records.values()))
        one = summary_rows([first])
        _plot(png, schedule, one, first["label"])
        written.append(png)
    return written
