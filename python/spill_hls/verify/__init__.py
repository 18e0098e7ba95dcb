"""Verification: the fixed-point emulator in the closed loop, bit accuracy against the csim, reports."""
