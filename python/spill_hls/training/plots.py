"""The paper's figures as PNGs: Figure 2 (SDF before vs after, per spill), Figure 1 (one spill)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import torch  # noqa: E402

from spill_hls.outputs import save_figure  # noqa: E402
from spill_hls.untrusted import plot_text  # noqa: E402


def sdf_scatter(
    path: str | Path, before: torch.Tensor, after: dict[str, torch.Tensor], title: str = ""
) -> Path:
    """Figure 2: each spill's open-loop SDF (x) against its corrected SDF (y), diagonal drawn."""
    fig, ax = plt.subplots(figsize=(5, 5), dpi=120)
    for name, values in after.items():
        ax.scatter(before.numpy(), values.numpy(), s=5, alpha=0.5, label=plot_text(name))
    ax.plot([0, 1], [0, 1], "k--", lw=1, label="y = x")
    ax.set(
        xlim=(0, 1),
        ylim=(0, 1),
        xlabel="SDF before correction (open loop)",
        ylabel="SDF after correction",
        title=plot_text(title),
    )
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def spill_traces(
    path: str | Path,
    raw: torch.Tensor,
    corrected: torch.Tensor,
    action: torch.Tensor,
    current: torch.Tensor,
    ramp_current: torch.Tensor,
    rail: float,
    title: str = "",
) -> Path:
    """Figure 1: raw vs corrected intensity with the action; quad current and its slew rate."""
    t = torch.arange(raw.numel()) * 0.1  # ms
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), dpi=120, sharex=True)
    top.plot(t, raw, lw=0.8, color="gray", label="raw intensity")
    top.plot(t, corrected, lw=0.8, color="C0", label="corrected intensity")
    top.set_ylabel("normalised intensity")
    right = top.twinx()
    right.plot(t, action, lw=0.8, color="C3", label="action")
    right.set_ylabel("action (A)")
    top.legend(loc="upper left", fontsize=8)
    top.set_title(plot_text(title))
    bottom.plot(t, ramp_current, color="m", lw=1, label="nominal ramp I_q")
    bottom.plot(t, current, color="C0", lw=0.8, label="corrected I_q")
    bottom.axhline(rail, color="r", ls="--", lw=1, label=f"{rail:.0f} A limit")
    bottom.set(xlabel="time (ms)", ylabel="quad current (A)")
    slew = bottom.twinx()
    slew.plot(t[1:], torch.diff(current), ":", color="C0", lw=0.8)
    slew.plot(t[1:], torch.diff(ramp_current), ":", color="m", lw=0.8)
    slew.set_ylabel("dI_q/dt (A per 0.1 ms)")
    bottom.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)
