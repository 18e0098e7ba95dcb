"""Identify the machine behind logged spills (spill-hls identify)."""
