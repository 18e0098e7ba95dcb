"""The paper's Figure 1 for one spill: raw vs corrected intensity with the action, and the current.

Upper panel: open-loop (raw) and closed-loop (corrected) intensity, the action on a second axis.
Lower panel: the corrected commanded current against the nominal ramp and the 80 A limit, with
the slew rate per 0.1 ms (dotted) on a second axis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spill_hls.loop import LoopResult
from spill_hls.outputs import save_figure
from spill_hls.sim.model import SpillModel
from spill_hls.untrusted import plot_text


def plot_spill(
    raw: LoopResult,
    corrected: LoopResult,
    model: SpillModel,
    path: str | Path,
    *,
    index: int = 0,
    title: str = "",
) -> None:
    """Write Figure 1 for spill `index` of two runs of the same spills to a PNG at `path` (whole,
    never through a link: outputs.save_figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfg = model.config
    t = (np.arange(cfg.cycles) + 1) * cfg.dt * 1e3  # ms, end of each cycle
    s_raw = raw.intensity[index].detach().cpu().double().numpy()
    s_cor = corrected.intensity[index].detach().cpu().double().numpy()
    act = corrected.action[index].detach().cpu().double().numpy()
    cur = corrected.current[index].detach().cpu().double().numpy()
    ramp = model.ramp_cycle.detach().cpu().double().numpy()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    ax1.plot(t, s_raw, color="0.6", lw=0.8, label=f"raw (SDF {float(raw.sdf[index]):.3f})")
    ax1.plot(t, s_cor, color="C0", lw=1.0, label=f"corrected (SDF {float(corrected.sdf[index]):.3f})")
    ax1.set_ylabel("normalised intensity s")
    ax1.legend(loc="upper left", fontsize=8)
    ax1b = ax1.twinx()
    ax1b.plot(t, act, color="C3", lw=0.8, alpha=0.8)
    ax1b.set_ylabel("action (A)", color="C3")
    ax2.plot(t, ramp, color="m", lw=1.2, label="nominal ramp $I_q$")
    ax2.plot(t, cur, color="C0", lw=1.0, label="corrected $I_q$")
    ax2.axhline(cfg.current_max, color="r", ls="--", lw=1.0, label=f"{cfg.current_max:g} A limit")
    ax2.set_ylabel("quadrupole current (A)")
    ax2.set_xlabel("time (ms)")
    ax2.legend(loc="upper left", fontsize=8)
    ax2b = ax2.twinx()
    ax2b.plot(t[1:], np.diff(ramp), color="m", ls=":", lw=1.0)
    ax2b.plot(t[1:], np.diff(cur), color="C0", ls=":", lw=1.0)
    ax2b.set_ylabel("$dI_q/dt$ (A per 0.1 ms)")
    if title:
        fig.suptitle(plot_text(title))
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
