"""spill-hls's ap_types headers under ASan+UBSan (reliability review D19) and 64 x 64-bit products
accumulated into a 64-bit type (D20), which compile with the vendor's headers and give the same
raw words with ours."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from spill_hls.vendor import vendor_ap_types_dir

ROOT = Path(__file__).resolve().parents[1] / "cpp"
CXX = shutil.which("g++")
pytestmark = pytest.mark.skipif(CXX is None, reason="g++ is needed")
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]

UB_DRIVER = r"""
#include <ap_fixed.h>
#include <climits>
#include <cstdio>
int main() {
    ap_fixed<16, 6> x = 1.5;
    ap_fixed<16, 6> l = x << INT_MIN, r = x >> INT_MIN;       // -INT_MIN overflowed; << and >> recursed
    bool b = x[200], bm = x[-1];                              // shift exponent 200 / -1
    x[130] = 1;                                               // shift exponent 130
    unsigned long long r1 = x.range(0, 5), r2 = x.range(200, 130);   // negative shift; shift 130
    x.range(3, 9) = 5;
    ap_fixed<8, 200> z = 0; ap_fixed<8, -100> t; t.V = 1;     // compare: shift exponent 300
    ap_int<128> mn = 1; mn <<= 127; ap_int<128> m1 = -1;
    ap_int<128> rem = mn % m1;                                // INT128_MIN % -1 overflows
    printf("%g %g %d %d %llu %llu %d %d %g\n", l.to_double(), r.to_double(), int(b), int(bm), r1, r2,
           int(z < t), int(rem == 0), x.to_double());
    return 0;
}
"""


def _build_and_run(tmp_path: Path, source: str, include: Path, flags: list[str], name: str) -> str:
    (tmp_path / f"{name}.cpp").write_text(source)
    exe = tmp_path / name
    subprocess.run(
        [
            CXX,
            "-std=c++17",
            "-O1",
            "-g",
            *flags,
            f"-I{include}",
            f"-I{ROOT}",
            str(tmp_path / f"{name}.cpp"),
            "-o",
            str(exe),
        ],
        check=True,
        capture_output=True,
    )
    r = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stderr == "", r.stderr[-3000:]
    return r.stdout


def test_header_edge_cases_are_defined(tmp_path):
    out = _build_and_run(tmp_path, UB_DRIVER, ROOT / "ap_types", SANITIZE, "ub")
    assert out.split() == ["0", "0", "0", "0", "0", "0", "1", "1", "1.5"]


MODES = ["AP_TRN", "AP_TRN_ZERO", "AP_RND", "AP_RND_ZERO", "AP_RND_INF", "AP_RND_MIN_INF", "AP_RND_CONV"]
COMPOUND = r"""
#include <ap_fixed.h>
#include <cstdio>
typedef unsigned long long u64;
static u64 s = 88172645463325252ull;
static u64 rnd() { s ^= s << 13; s ^= s >> 7; s ^= s << 17; return s; }
template <class T> static T make(u64 raw) { T v; v.range(T::width - 1, 0) = raw; return v; }
template <class Acc, class X> static void run() {
    for (int i = 0; i < 2000; ++i) {
        u64 ra = rnd(), rb = rnd(), rc = rnd();
        int k = i % 4;  // small, large, extreme and sign-mixed magnitudes
        if (k == 0) { ra >>= 40; rb >>= 40; } else if (k == 1) { ra = (u64)((long long)ra >> 20); }
        else if (k == 2) { ra = 1ull << 63; rb = i & 1 ? 1ull << 63 : ~0ull >> 1; }
        X a = make<X>(ra), b = make<X>(rb);
        Acc acc = make<Acc>(rc), sub = make<Acc>(rc);
        acc += a * b;
        sub -= a * b;
        printf("%llx %llx\n", (u64)acc.range(Acc::width - 1, 0).to_uint64(),
               (u64)sub.range(Acc::width - 1, 0).to_uint64());
    }
}
int main() {
%CASES%
    return 0;
}
"""


def test_64_bit_product_accumulates_like_the_vendor(tmp_path):
    """D20: `acc += a * b` with 64-bit operands failed a static_assert (129-bit intermediate)."""
    vendor = vendor_ap_types_dir()
    if vendor is None:
        pytest.skip("vendor ap_types headers unavailable")
    cases = []
    for q in MODES:
        for o in ("AP_SAT", "AP_WRAP"):
            cases.append(f"    run<ap_fixed<64, 32, {q}, {o}>, ap_fixed<64, 32> >();")
            cases.append(f"    run<ap_fixed<64, 40, {q}, {o}>, ap_fixed<64, 20> >();")
        cases.append(f"    run<ap_ufixed<64, 30, {q}, AP_SAT>, ap_ufixed<64, 33> >();")
    src = COMPOUND.replace("%CASES%", "\n".join(cases))
    ours = _build_and_run(tmp_path, src, ROOT / "ap_types", SANITIZE, "ours")
    theirs = _build_and_run(tmp_path, src, vendor, [], "vendor")
    ours, theirs = ours.splitlines(), theirs.splitlines()
    assert len(ours) == len(theirs) == 2000 * len(cases)
    mismatch = [(i, a, b) for i, (a, b) in enumerate(zip(ours, theirs, strict=True)) if a != b]
    assert not mismatch, mismatch[:5]
