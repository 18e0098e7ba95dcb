"""The estimator: latency (cycles per tick against the 100 us budget) and resources (DSP, LUT, FF,
BRAM) of an IR (spill_hls.ir) on a named part, without vendor tools.

- estimate.py: one analytic model per kernel, with named, sourced constants;
- csd.py: constant weights (reuse factor 1) by their canonical-signed-digit form;
- hls4ml.py: the hls4ml-layout mode (hls4ml's kernels on the same rules), for comparing with an
  hls4ml design and for checking the rules against its published reports;
- bands.py: the measured error per figure on those reports (what verify prints);
- parts.py: the FPGA families and parts it knows.
The public reports are tests/data/synthesis_reports.json; bench/anchor.py turns their rows (and the
DESIGN.md anchor) into IRs, bench/bench_estimate.py prints the comparison.
"""
