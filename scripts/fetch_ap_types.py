#!/usr/bin/env python3
"""Fetch the vendor's ap_types headers (hls4ml 1.3.0 wheel) into the cache and print the folder.

Prefers $XILINX_HLS/include when set; idempotent. Exit status 1 if the headers cannot be had.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from spill_hls.vendor import vendor_ap_types_dir  # noqa: E402


def main() -> int:
    d = vendor_ap_types_dir(fetch=True)
    if d is None:
        print("error: could not fetch the vendor ap_types headers", file=sys.stderr)
        return 1
    print(d)
    return 0


if __name__ == "__main__":
    sys.exit(main())
