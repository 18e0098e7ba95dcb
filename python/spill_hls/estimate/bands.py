"""The estimator's measured error, per figure: |estimate / published - 1| over the public hls4ml
synthesis reports of tests/data/synthesis_reports.json (9 GRU cells, 13 dense layers; Vivado HLS
2019.1/2019.2/2020.1 and Vitis HLS 2024.1), estimated in the hls4ml-layout mode. verify prints
these next to its figures. bench/bench_estimate.py recomputes them and tests/test_estimate_reports.py
fails if they drift from the fixture.

What they cover: the estimator's rules on hls4ml's kernels. spill-hls's own kernels (kernels.h) have
no published synthesis, so for a spill-hls design these bands are a floor, not a bound. Several LUT
and FF constants of the hls4ml layout are read from these same reports (estimate/hls4ml.py says
which), so the LUT and FF bands are partly in-sample.
"""

from __future__ import annotations

#: (median, worst, rows) of |error| per figure, pooled over the GRU cells and dense layers.
ERROR_BANDS: dict[str, tuple[float, float, int]] = {
    "cycles": (0.01, 0.07, 20),
    "dsp": (0.00, 0.03, 22),
    "lut": (0.05, 4.71, 20),
    "ff": (0.11, 0.40, 20),
    "bram": (0.00, 0.02, 14),
}


def band_text(figure: str) -> str:
    """ "median 5 %, worst 471 % over 20 reports" for one figure."""
    median, worst, n = ERROR_BANDS[figure]
    return f"median {100 * median:.0f} %, worst {100 * worst:.0f} % over {n} reports"
