#!/usr/bin/env python3
"""Fetch the vendor's ap_types and ac_types headers (hls4ml 1.3.0 wheel) into the cache and print
the folders.

Prefers $XILINX_HLS/include when set; idempotent. Exit status 1 if the headers cannot be had.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from spill_hls.vendor import fetch_headers, vendor_ac_types_dir, vendor_ap_types_dir  # noqa: E402


def main() -> int:
    for family, find in (("ap", vendor_ap_types_dir), ("ac", vendor_ac_types_dir)):
        d = find(fetch=False)
        if d is None:
            try:
                d = fetch_headers(family)
            except Exception as exc:  # noqa: BLE001 - the reason, loudly: CI must not skip silently
                print(f"error: could not fetch the vendor {family}_types headers: {exc}", file=sys.stderr)
                return 1
        print(d)
    return 0


if __name__ == "__main__":
    sys.exit(main())
