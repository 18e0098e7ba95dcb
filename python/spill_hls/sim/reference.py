"""The third-party reference spills (Mu2e-doc-33344) and the statistics comparing the model to them.

Statistics of a spill binned at 0.1 ms (the control rate): SDF, the fraction of bins below
0.1 x mean (gaps) and above 2 x mean (bursts), the largest bin over the mean, and the share of
the fluctuation power (DC removed) between 60 Hz and 1 kHz.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

#: Environment variable naming the folder of the reference files.
REFERENCE_ENV = "SPILL_HLS_REFERENCE_DIR"
REFERENCE_FILES = ("Normal.txt", "Pathological.txt")
STAT_NAMES = ("sdf", "below_0.1", "above_2", "max_over_mean", "power_60_1000Hz")


def load_reference(path: str | Path, *, bin_s: float = 1e-4) -> np.ndarray:
    """Protons per bin_s bin of one reference file (time in ms, protons per pulse), full bins only.

    Raises ValueError with one line for a file that is not two columns of finite numbers
    spanning at least two bins with protons in them (so no statistic below is NaN).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy's "input contained no data": refused below
        try:
            data = np.loadtxt(path, ndmin=2)
        except UnicodeDecodeError as exc:
            raise ValueError(f"{path}: not a text file") from exc
    if data.shape[1] != 2 or data.shape[0] < 2:
        raise ValueError(f"{path}: expected two columns (time in ms, protons) on at least two lines")
    if not np.isfinite(data).all() or (data[:, 0] < 0).any() or (data[:, 1] < 0).any():
        raise ValueError(f"{path}: times and proton counts must be finite and non-negative")
    span = float(data[:, 0].max()) * 1e-3 / bin_s + 1e-9
    if not 2 <= span < 10**7 + 1:  # checked before int(): 1e300 ms printed a 300-digit count (L8)
        raise ValueError(f"{path}: the spill spans {span:.4g} bins of {bin_s:g} s; expected 2 to 10^7")
    bins = int(np.floor(span))
    idx = np.floor(data[:, 0] * 1e-3 / bin_s + 1e-9).astype(np.int64)
    keep = (idx >= 0) & (idx < bins)
    out = np.bincount(idx[keep], weights=data[keep, 1], minlength=bins)[:bins]
    if not out.sum() > 0:
        raise ValueError(f"{path}: no protons in the spill")
    return out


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


class ReferenceMissing(FileNotFoundError):
    """The reference spills are not where spill-hls looks; the message says where to put them."""


def default_reference_dir() -> Path | None:
    """$SPILL_HLS_REFERENCE_DIR, else shared/reference-spills beside a source checkout or the
    current folder; None where none of these holds the files.

    The files are third-party data with no licence, so they are neither shipped with the package
    nor kept in the repository; a source checkout (or CI's clone) finds them in ../shared next to
    the repository.
    """
    if os.environ.get(REFERENCE_ENV):
        return Path(os.environ[REFERENCE_ENV])
    tail = Path("shared") / "reference-spills"
    candidates = [Path.cwd().parent / tail, Path.cwd() / tail]
    checkout = Path(__file__).resolve().parents[3]  # python/spill_hls/sim -> the repository root
    if (checkout / "pyproject.toml").is_file():  # a source tree, not an installed wheel
        candidates.insert(0, checkout.parent / tail)
    return next((c for c in candidates if _has_files(c)), None)


def _has_files(directory: Path) -> bool:
    return all((directory / name).is_file() for name in REFERENCE_FILES)


def missing_message(directory: Path | None) -> str:
    """One line: which files are missing and where to put them."""
    files = " and ".join(REFERENCE_FILES)
    where = f"not found in {directory}" if directory is not None else "not found"
    return (
        f"reference spills {files} (Mu2e-doc-33344) {where}; put them in a folder and name it "
        f"with ${REFERENCE_ENV} or --reference-dir"
    )


def reference_stats(directory: str | Path | None = None) -> dict[str, dict[str, float]]:
    """{file name: {statistic: value}} for the reference spills found in `directory`."""
    directory = default_reference_dir() if directory is None else Path(directory)
    if directory is None or not _has_files(directory):
        raise ReferenceMissing(missing_message(directory))
    out = {}
    for name in REFERENCE_FILES:
        st = spill_stats(load_reference(directory / name))
        out[name] = {k: float(v[0]) for k, v in st.items()}
    return out
