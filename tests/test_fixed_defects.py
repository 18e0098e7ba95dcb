"""Defects of the vendor's ap_types (hls4ml 1.3.0 wheel) where our core gives the
mathematically defined result. Each test runs the same C++ against both and checks both answers,
so a fixed vendor release shows up here as a failure to re-read."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from _fixed_harness import OURS

from spill_hls.fixed import convert_raw, quantize, quantize_raw
from spill_hls.vendor import vendor_ap_types_dir

DEFECTS = r"""
#include "ap_fixed.h"
#include <cstdio>
int main() {
  ap_int<8> i1 = -0.1; ap_int<8> i2 = -0.3; ap_int<8> i3 = -0.7; ap_int<8> i4 = -1.5;
  printf("int %d %d %d %d\n", i1.to_int(), i2.to_int(), i3.to_int(), i4.to_int());
  ap_fixed<8,3,AP_RND,AP_WRAP_SM> w1 = 7.984375; ap_fixed<8,3,AP_RND,AP_WRAP_SM> w2 = 8.0;
  printf("wsm %d %d\n", (int)w1.range(7, 0).to_uint64(), (int)w2.range(7, 0).to_uint64());
  ap_fixed<8,4> a = -1; ap_ufixed<50,14> c = 0; ap_fixed<56,5> e = -1;
  printf("cmp %d %d %d\n", (int)(a < c), (int)(e < c), (int)(e > c));
  ap_fixed<1,0> z = -0.5; ap_fixed<4,-2> y = -0.0625;
  printf("toint %d %d\n", z.to_int(), y.to_int());
  return 0;
}
"""

ABORT = r"""
#include "ap_fixed.h"
#include <cstdio>
int main() {
  ap_fixed<4,-4> s = -0.00390625;   // every bit of s lies below the LSB (0.25) of t
  ap_fixed<8,6,AP_RND> t = s;
  printf("%d\n", (int)t.range(7, 0).to_uint64());
  return 0;
}
"""


@pytest.fixture(scope="module")
def vendor():
    d = vendor_ap_types_dir(fetch=True)
    if d is None:
        pytest.skip("vendor ap_types headers could not be fetched (scripts/fetch_ap_types.py)")
    return d


def _run(src: str, include: Path, tmp: Path, name: str) -> subprocess.CompletedProcess:
    cpp, exe = tmp / f"{name}.cpp", tmp / name
    cpp.write_text(src)
    subprocess.run(
        ["g++", "-std=c++17", "-O1", "-w", f"-I{include}", str(cpp), "-o", str(exe)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    return subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)


def _table(out: str) -> dict[str, list[int]]:
    return {ln.split()[0]: [int(v) for v in ln.split()[1:]] for ln in out.splitlines()}


@pytest.fixture(scope="module")
def both(vendor, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("defects")
    return {
        "vendor": _table(_run(DEFECTS, vendor, tmp, "v").stdout),
        "ours": _table(_run(DEFECTS, OURS, tmp, "o").stdout),
    }


def test_ap_int_from_small_negative_double(both):
    """ap_int<8>(-0.1): C truncation gives 0; the vendor gives +1 for every x in (-0.5, 0)."""
    assert both["vendor"]["int"] == [1, 1, 0, -1]
    assert both["ours"]["int"] == [0, 0, 0, -1]


def test_wrap_sm_rounding_carry(both):
    """Quantise first, then overflow: 7.984375 rounds to 8.0 in ap_fixed<8,3,AP_RND,AP_WRAP_SM>,
    so both must wrap alike (raw 0xff = -1/32). The vendor reads the bit above the MSB before
    rounding and gives 0 for 7.984375 but 0xff for 8.0."""
    assert both["vendor"]["wsm"] == [0, 255]
    assert both["ours"]["wsm"] == [255, 255]
    fmt = "ap_fixed<8,3,AP_RND,AP_WRAP_SM>"
    assert quantize_raw([7.984375, 8.0], fmt).tolist() == [-1, -1]


def test_signed_unsigned_comparison(both):
    """-1 < 0 is true; the vendor compares a negative signed value with a wide unsigned one as
    unsigned (ap_fixed<8,4>(-1) < ap_ufixed<50,14>(0) is false, ap_fixed<56,5>(-1) > it is true)."""
    assert both["vendor"]["cmp"] == [0, 0, 1]
    assert both["ours"]["cmp"] == [1, 1, 0]


def test_to_int_with_nonpositive_integer_bits(both):
    """to_int() truncates toward zero: -0.5 and -0.0625 give 0. The vendor gives -1 (I = 0: the
    +1 correction overflows a 1-bit integer; I < 0: an uninitialised value, -1 here)."""
    assert both["ours"]["toint"] == [0, 0]
    assert both["vendor"]["toint"][0] == -1


def test_conversion_below_lsb_aborts_in_vendor(vendor, tmp_path):
    """A rounding fixed-to-fixed conversion whose source bits all lie below the target LSB
    aborts the vendor's csim on an assertion; ours rounds (-2^-8 to the nearest 0.25: 0)."""
    v = _run(ABORT, vendor, tmp_path, "v")
    assert v.returncode != 0 and "beyond MSB" in v.stderr
    o = _run(ABORT, OURS, tmp_path, "o")
    assert o.returncode == 0 and o.stdout.split() == ["0"]
    raw = quantize_raw([-0.00390625], "ap_fixed<4,-4>")
    assert convert_raw(raw, "ap_fixed<4,-4>", "ap_fixed<8,6,AP_RND>").tolist() == [0]
    assert convert_raw(raw, "ap_fixed<4,-4>", "ap_fixed<8,6,AP_TRN>").tolist() == [-1]


def test_nan_is_zero_and_infinity_saturates():
    """Our defined specials (the vendor reads NaN's bits as a number): NaN -> 0; +-inf -> the
    rails in AP_SAT, 0 in AP_SAT_ZERO, the bits of +-2^1024 (0) in AP_WRAP."""
    x = np.array([np.nan, np.inf, -np.inf])
    assert quantize(x, "ap_fixed<8,3,AP_RND,AP_SAT>").tolist() == [0.0, 3.96875, -4.0]
    assert quantize(x, "ap_fixed<8,3,AP_RND,AP_SAT_SYM>").tolist() == [0.0, 3.96875, -3.96875]
    assert quantize(x, "ap_fixed<8,3,AP_RND,AP_SAT_ZERO>").tolist() == [0.0, 0.0, 0.0]
    assert quantize(x, "ap_fixed<8,3>").tolist() == [0.0, 0.0, 0.0]
    assert quantize(x, "ap_ufixed<8,3,AP_TRN,AP_SAT>").tolist() == [0.0, 7.96875, 0.0]
