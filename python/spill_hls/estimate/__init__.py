"""The estimator: latency (cycles per tick against the 100 us budget) and resources (DSP, LUT, FF,
BRAM) of an IR (spill_hls.ir) on a named part, without vendor tools.

- estimate.py: one analytic model per kernel, with named, sourced constants;
- parts.py: the FPGA families and parts it knows.
The calibration fixture (the public hls4ml GRU anchor as an IR) is bench/anchor.py.
"""
