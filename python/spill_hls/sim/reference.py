"""The third-party reference spills (Mu2e-doc-33344) and the statistics comparing the model to them.

Statistics of a spill binned at 0.1 ms (the control rate): SDF, the fraction of bins below
0.1 x mean (gaps) and above 2 x mean (bursts), the largest bin over the mean, and the share of
the fluctuation power (DC removed) between 60 Hz and 1 kHz.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

#: Environment variable naming the folder of the reference files.
REFERENCE_ENV = "SPILL_HLS_REFERENCE_DIR"
REFERENCE_FILES = ("Normal.txt", "Pathological.txt")
STAT_NAMES = ("sdf", "below_0.1", "above_2", "max_over_mean", "power_60_1000Hz")


def load_reference(path: str | Path, *, bin_s: float = 1e-4) -> np.ndarray:
    """Protons per bin_s bin of one reference file (time in ms, protons per pulse), full bins only."""
    data = np.loadtxt(path)
    if data.ndim != 2 or data.shape[1] != 2:
        raise ValueError(f"{path}: expected two columns (time in ms, protons)")
    bins = int(np.floor(data[:, 0].max() * 1e-3 / bin_s + 1e-9))
    idx = np.floor(data[:, 0] * 1e-3 / bin_s + 1e-9).astype(np.int64)
    keep = (idx >= 0) & (idx < bins)
    return np.bincount(idx[keep], weights=data[keep, 1], minlength=bins)[:bins]


def spill_stats(trace: np.ndarray, *, bin_s: float = 1e-4) -> dict[str, np.ndarray]:
    """The comparison statistics of each spill of a (B, T) (or (T,)) binned trace."""
    s = np.atleast_2d(np.asarray(trace, dtype=np.float64))
    mean = s.mean(axis=1, keepdims=True)
    m2 = (s * s).mean(axis=1)
    fluct = np.fft.rfft(s - mean, axis=1)
    power = np.abs(fluct) ** 2
    freq = np.fft.rfftfreq(s.shape[1], d=bin_s)
    band = (freq >= 60.0) & (freq <= 1000.0)
    total = np.maximum(power[:, 1:].sum(axis=1), 1e-300)
    return {
        "sdf": mean[:, 0] ** 2 / m2,
        "below_0.1": (s < 0.1 * mean).mean(axis=1),
        "above_2": (s > 2.0 * mean).mean(axis=1),
        "max_over_mean": s.max(axis=1) / mean[:, 0],
        "power_60_1000Hz": power[:, band].sum(axis=1) / total,
    }


def default_reference_dir() -> Path:
    """$SPILL_HLS_REFERENCE_DIR, else the project's shared/reference-spills beside the checkout.

    The files are third-party data and are not shipped with the package; a source checkout (or
    CI's clone, run from its root) finds them in ../shared next to the repository.
    """
    if os.environ.get(REFERENCE_ENV):
        return Path(os.environ[REFERENCE_ENV])
    tail = Path("shared") / "reference-spills"
    candidates = [Path(__file__).resolve().parents[4] / tail, Path.cwd().parent / tail, Path.cwd() / tail]
    return next((c for c in candidates if c.is_dir()), candidates[0])


def reference_stats(directory: str | Path | None = None) -> dict[str, dict[str, float]]:
    """{file name: {statistic: value}} for the reference spills found in `directory`."""
    directory = default_reference_dir() if directory is None else directory
    out = {}
    for name in REFERENCE_FILES:
        path = Path(directory) / name
        if not path.is_file():
            raise FileNotFoundError(f"reference spill not found: {path}")
        st = spill_stats(load_reference(path))
        out[name] = {k: float(v[0]) for k, v in st.items()}
    return out
