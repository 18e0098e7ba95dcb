"""What a design is built for: the FPGA parts and their families (parts.py), read by the converter
(the default part, `--part`, the vendor a backend takes) and the estimator (DSPs, RAM blocks, LUTs)."""
