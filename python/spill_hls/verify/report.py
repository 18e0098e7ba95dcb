"""The verify report in the project folder: verify_report.md, verify_report.json and two PNGs
(SDF fixed vs float per spill; the error trace of the worst spill)."""

from __future__ import annotations

import json
import math
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np

from spill_hls.outputs import atomic_path, save_figure
from spill_hls.untrusted import display, markdown, plot_text
from spill_hls.verify.check import VerifyResult

FILES = ("verify_report.md", "verify_report.json", "verify_sdf.png", "verify_worst_spill.png")
NOT_CHECKED = "not checked against the csim (--csim-spills 0)"
#: What a reader can expect to see again (issue 31): the words are integer arithmetic; the float
#: model runs on the float32 kernels torch picks for the CPU (AVX2 / AVX-512), which round apart.
REPRODUCIBLE = (
    "  reproducible: bit for bit, emulator vs csim and a rerun on this machine; SDF float and "
    "SDF loss vary slightly across CPUs (the float model's float32 kernels differ)"
)


def summary_lines(r: VerifyResult) -> list[str]:
    """The short text the CLI prints (and the report's first section)."""
    s = r.summary()
    lines = [
        f"spill-hls verify {display(r.project, '?')} ({display(r.name)}): {r.spills} evaluation spills x "
        f"{r.action_float.shape[1]} ticks",
        f"  SDF float  {s['sdf_float_mean']:.4f} +- {s['sdf_float_std']:.4f}",
        f"  SDF fixed  {s['sdf_fixed_mean']:.4f} +- {s['sdf_fixed_std']:.4f}",
        f"  SDF loss   mean {s['sdf_loss_mean']:+.5f}, worst {s['sdf_loss_max']:+.5f} "
        f"(spill {s['sdf_loss_worst_spill']}); tolerance {r.tolerance:g}",
        f"  overflows  {s['overflows']}"
        + (
            " ("
            + ", ".join(
                f"{k}: {v['saturations']} sat / {v['wraps']} wrap"
                for k, v in s["overflows_by_tensor"].items()
            )
            + ")"
            if s["overflows"]
            else ""
        ),
        "  bit accuracy vs "
        + ("RTL" if r.synthesis is not None else "csim")
        + ": "
        + (NOT_CHECKED if r.bit is None else r.bit.summary()),
        REPRODUCIBLE,
    ]
    if r.synthesis is not None:
        from spill_hls.hls.backends.rtl.verify import synthesis_lines

        lines += synthesis_lines(r.synthesis)
    if r.estimate is not None:
        from spill_hls.estimate.bands import ERROR_BANDS
        from spill_hls.estimate.estimate import uncalibrated_text

        e = r.estimate
        u = e["units"]

        def band(k: str) -> str:
            if e.get("uncalibrated"):
                return "uncalibrated"
            median, worst, _ = ERROR_BANDS[k]
            return f"median {100 * median:.0f} % / worst {100 * worst:.0f} %"

        lines.append(
            f"  latency    {e['latency_cycles']} cycles at {e['clock_period_ns']:g} ns = "
            f"{e['latency_us']:.3f} us of {e['budget_us']:g} us (estimate, "
            + ("uncalibrated)" if e.get("uncalibrated") else f"error {band('cycles')})")
        )
        if e.get("uncalibrated"):
            why = uncalibrated_text(e["uncalibrated"])
            lines.append(f"  resources  on {e['part']}, estimates, not calibrated: {why}:")
        else:
            lines.append(
                f"  resources  on {e['part']}, estimates; the rules' error on public hls4ml reports, "
                "median / worst:"
            )
        for k, unit in (("dsp", u["dsp"]), ("lut", u["lut"]), ("ff", "FF"), ("bram", u["bram"])):
            lines.append(f"    {unit:<8} {e[k]:>8} ({100 * e['share'][k]:4.1f} %)  {band(k)}")
    if r.stress is not None:
        lines += r.stress.lines()
    if r.failures:
        lines.append("  FAIL: " + "; ".join(r.failures))
    else:  # a skipped csim is no evidence of bit accuracy: say so on the verdict line too
        lines.append(
            "  PASS"
            if r.bit is not None
            else "  PASS (SDF, latency, resources only; not checked against the csim)"
        )
    return lines


def _markdown(r: VerifyResult) -> str:
    out = ["# spill-hls verify", "", "```", *summary_lines(r), "```", ""]
    if r.estimate is not None:
        from spill_hls.estimate.estimate import Estimate, LayerEstimate, format_estimate

        e = dict(r.estimate)
        e.pop("fits", None)
        e.pop("bram18k", None)
        e.pop("error_bands", None)
        e["layers"] = [LayerEstimate(**ly) for ly in e["layers"]]
        out += ["## Latency and resources", "", format_estimate(Estimate(**e)), ""]
    if r.bit is not None and not r.bit.bit_exact:
        out += ["## Bit mismatches (first 10)", "", "| spill | step | emulator | csim |", "|---|---|---|---|"]
        out += [f"| {m.spill} | {m.step} | {m.emulator} | {m.csim} |" for m in r.bit.first]
        out.append("")
    if r.overflow_total:
        out += ["## Overflows", "", "| variable | saturations | wraps |", "|---|---|---|"]
        out += [f"| {k} | {s} | {w} |" for k, (s, w) in r.overflows.items() if s or w]
        out.append("")
    out += [
        "## Figures",
        "",
        "![SDF per spill](verify_sdf.png)",
        "",
        "![worst spill](verify_worst_spill.png)",
        "",
    ]
    if r.notes:
        out += ["## Notes", "", *[f"- {markdown(n)}" for n in r.notes], ""]
    return "\n".join(out)


def _plots(r: VerifyResult, sdf_png: Path, worst_png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 5))
    ax.scatter(r.sdf_float, r.sdf_fixed, s=6, alpha=0.6)
    lo = float(min(r.sdf_float.min(), r.sdf_fixed.min()))
    hi = float(max(r.sdf_float.max(), r.sdf_fixed.max()))
    ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
    ax.set_xlabel("SDF, float model")
    ax.set_ylabel("SDF, fixed point (emulator)")
    ax.set_title(f"{plot_text(r.name)}: {r.spills} evaluation spills")
    fig.tight_layout()
    save_figure(fig, sdf_png, dpi=110)

    k = r.worst_spill
    t = np.arange(r.action_float.shape[1]) * 0.1  # ms
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    a1.plot(t, r.intensity_float[k], lw=0.8, label="float")
    a1.plot(t, r.intensity_fixed[k], lw=0.8, label="fixed")
    a1.set_ylabel("intensity s")
    a1.legend(loc="best")
    a2.plot(t, r.action_fixed[k] - r.action_float[k], lw=0.8, color="C3")
    a2.set_ylabel("action fixed - float (A)")
    a2.set_xlabel("time (ms)")
    a1.set_title(f"worst spill {k}: SDF float {r.sdf_float[k]:.4f}, fixed {r.sdf_fixed[k]:.4f}")
    fig.tight_layout()
    save_figure(fig, worst_png, dpi=110)


def json_safe(o: Any) -> Any:
    """`o` with every non-finite float as null: JSON has no NaN (M14)."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: json_safe(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [json_safe(v) for v in o]
    return o


def write_report(r: VerifyResult, root: str | Path | None = None) -> list[Path]:
    """Write the report files into the project folder (or `root`); returns their paths."""
    root = Path(root or r.project)
    summary: dict[str, Any] = r.summary()
    summary["sdf_float_per_spill"] = r.sdf_float.tolist()
    summary["sdf_fixed_per_spill"] = r.sdf_fixed.tolist()
    # Each file through a temporary one renamed into place (never through a symbolic link planted in
    # the folder), and the four renamed only once all are written: a failure leaves the old report
    # whole, not a mix of two runs (M9).
    with ExitStack() as stack:
        tmp = {name: stack.enter_context(atomic_path(root / name)) for name in FILES}
        _plots(r, tmp["verify_sdf.png"], tmp["verify_worst_spill.png"])
        tmp["verify_report.json"].write_text(
            json.dumps(json_safe(summary), indent=1, allow_nan=False) + "\n", encoding="utf-8"
        )
        tmp["verify_report.md"].write_text(_markdown(r), encoding="utf-8", errors="replace")
    return [root / f for f in FILES]
