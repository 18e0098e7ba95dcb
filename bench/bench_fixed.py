"""Benchmark of the fixed-point core: quantising 1e6 doubles (our numpy API, the vendor header's
scalar loop, the `quantizers` package), the compile time of a TU including our ap_fixed.h vs the
vendor's, and a differential sweep of >= 1e6 cases against the vendor headers.

    python bench/bench_fixed.py [--out bench/results/fixed.md] [--sweep-per-format 1300]
    python bench/bench_fixed.py --timing-only      # the quantisation table alone (~10 s)

Needs g++, the vendor headers (scripts/fetch_ap_types.py) and, for its column only,
`pip install quantizers==1.2.2` (not a project dependency).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import _fixed_harness as H  # noqa: E402
from spill_hls._core import fixed as _fx  # noqa: E402

from spill_hls.fixed import O_MODES, Q_MODES, Format, quantize, quantize_raw  # noqa: E402
from spill_hls.vendor import vendor_ac_types_dir, vendor_ap_types_dir  # noqa: E402

FMT = Format(16, 6, True, "AP_RND", "AP_SAT")
N = 1_000_000

LOOP = r"""
#include "ap_fixed.h"
#include <chrono>
#include <cstdio>
#include <cstdlib>
int main(int, char** argv) {
  long n = std::atol(argv[1]);
  double* x = (double*)std::malloc(8 * n); long long* out = (long long*)std::malloc(8 * n);
  FILE* f = std::fopen(argv[2], "rb"); if (std::fread(x, 8, n, f)) {} std::fclose(f);
  double best = 1e30;
  for (int rep = 0; rep < 3; ++rep) {
    auto t0 = std::chrono::steady_clock::now();
    for (long i = 0; i < n; ++i) { ap_fixed<16,6,AP_RND,AP_SAT> v = x[i];
      out[i] = (long long)v.range(15, 0).to_uint64(); }
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (s < best) best = s;
  }
  long long sum = 0; for (long i = 0; i < n; ++i) sum += out[i];
  std::printf("%.6f %lld\n", best, sum);
  return 0;
}
"""

#: The same loop on the vendor's ac_fixed (Intel/Mentor ac_types, hls4ml 1.3.0's Quartus templates).
AC_FMT = "ac_fixed<16,6,true,AC_RND,AC_SAT>"
AC_LOOP = LOOP.replace('#include "ap_fixed.h"', '#include "ac_fixed.h"').replace(
    "ap_fixed<16,6,AP_RND,AP_SAT> v = x[i];\n      out[i] = (long long)v.range(15, 0).to_uint64();",
    "ac_fixed<16,6,true,AC_RND,AC_SAT> v = x[i];\n"
    "      out[i] = (long long)(v.template slc<16>(0).to_uint64() & 0xFFFF);",
)

SMALL_TU = r"""
#include "ap_fixed.h"
ap_fixed<16,6,AP_RND,AP_SAT> f(ap_fixed<16,6> a, ap_fixed<8,2> b) { return a * b + a; }
"""


def best_of(fn, reps: int = 5) -> float:
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def g_compile(src: str, include: Path, tmp: Path, name: str, flags=("-O2",), link=True) -> float:
    cpp = tmp / f"{name}.cpp"
    cpp.write_text(src)
    cmd = ["g++", "-std=c++17", *flags, "-w", f"-I{include}", str(cpp), "-o", str(tmp / name)]
    if not link:
        cmd.insert(1, "-c")
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0


def bench_quantise(vendor: Path, tmp: Path, reps: int) -> list[str]:
    rng = np.random.default_rng(0)
    x = rng.uniform(-40, 40, N)
    x.tofile(tmp / "x.bin")
    ours_raw = quantize_raw(x, FMT)
    fns = {
        "spill_hls.fixed.quantize (numpy, C++ core; fast path)": lambda: quantize(x, FMT),
        "spill_hls.fixed.quantize_raw (raw int64; fast path)": lambda: quantize_raw(x, FMT),
        "general exact path (`_core.fixed.quantize(..., general=True)`)": lambda: _fx.quantize(
            x, FMT.spec, general=True
        ),
    }
    notes = {k: "reference" for k in fns}
    try:
        from quantizers import get_fixed_quantizer_np

        q = get_fixed_quantizer_np("RND", "SAT")
        name = "quantizers 1.2.2 get_fixed_quantizer_np('RND','SAT')"
        fns[name] = lambda: q(x, 1.0, 5.0, 10.0)
        agree = float(np.mean(q(x, 1.0, 5.0, 10.0) == quantize(x, FMT)))
        notes[name] = f"{100 * agree:.4f}% values equal"
    except ImportError:
        fns["quantizers 1.2.2 (not installed)"] = None
        notes["quantizers 1.2.2 (not installed)"] = "-"
    best = {k: float("inf") if f else float("nan") for k, f in fns.items()}
    for _ in range(reps):  # interleaved, so that a busy spell of the machine hits all alike
        for k, f in fns.items():
            if f is not None:
                best[k] = min(best[k], best_of(f, 1))
    ac_raw = quantize_raw(x, AC_FMT)
    t_ac = min(best_of(lambda: quantize_raw(x, AC_FMT), 1) for _ in range(reps))
    rows = [(k, best[k], notes[k]) for k in fns]
    rows.append((f"spill_hls.fixed.quantize_raw to `{AC_FMT}` (fast path)", t_ac, "reference (ac_fixed)"))
    loops = [
        ("vendor ap_fixed.h scalar loop (g++ -O2)", vendor, LOOP, ours_raw),
        ("our ap_fixed.h scalar loop (g++ -O2)", H.OURS, LOOP, ours_raw),
    ]
    ac_vendor = vendor_ac_types_dir(fetch=True)
    if ac_vendor is not None:
        name = f"vendor ac_fixed.h scalar loop (g++ -O2), `{AC_FMT}`"
        loops.append((name, ac_vendor, AC_LOOP, ac_raw))
    for name, inc, loop, ref_raw in loops:
        g_compile(loop, inc, tmp, "loop")
        out = subprocess.run(
            [str(tmp / "loop"), str(N), str(tmp / "x.bin")], check=True, capture_output=True, text=True
        ).stdout.split()
        raw_sum = int(out[1])
        wrapped = int(((ref_raw & 0xFFFF).astype(np.int64)).sum())
        rows.append((name, float(out[0]), "raw sum equal" if raw_sum == wrapped else "DIFFERS"))
    lines = [
        f"Quantising {N:,} doubles uniform in [-40, 40) to `{FMT}` (best of {reps} "
        "interleaved runs; the C++ loops best of 3):",
        "",
        "| implementation | time (ms) | ns/value | agreement |",
        "|---|---:|---:|---|",
    ]
    for name, t, note in rows:
        lines.append(f"| {name} | {1e3 * t:.1f} | {1e9 * t / N:.1f} | {note} |")
    return lines


def bench_compile(vendor: Path, tmp: Path) -> list[str]:
    res = {}
    for name, inc in (("ours", H.OURS), ("vendor", vendor)):
        ts = [g_compile(SMALL_TU, inc, tmp, f"c_{name}", ("-O1",), link=False) for _ in range(5)]
        res[name] = statistics.median(ts)
    return [
        "Compile time of a TU including `ap_fixed.h` with one small function "
        "(`g++ -std=c++17 -O1 -c`, median of 5):",
        "",
        "| headers | seconds |",
        "|---|---:|",
        f"| ours (cpp/ap_types) | {res['ours']:.3f} |",
        f"| vendor (hls4ml 1.3.0) | {res['vendor']:.3f} |",
    ]


def sweep_formats() -> list[Format]:
    out = []
    for w, i in ((8, 3), (5, -2), (4, 7), (1, 1), (3, 0), (13, 13), (20, -5)):
        for s in (True, False):
            for q in Q_MODES:
                for o in O_MODES:
                    if o == "AP_WRAP_SM" and not s:
                        continue
                    for n in (0, 1, 2, w) if o in ("AP_WRAP", "AP_WRAP_SM") else (0,):
                        if n <= w:
                            out.append(Format(w, i, s, q, o, n))
    for w in range(1, 65):
        out += [
            Format(w, w // 2, True, "AP_RND_CONV", "AP_SAT"),
            Format(w, w - 3, False, "AP_TRN", "AP_WRAP"),
            Format(w, 2, True, "AP_RND", "AP_WRAP"),
        ]
    return list(dict.fromkeys(out))


def bench_sweep(vendor: Path, per_format: int, n_triples: int) -> list[str]:
    rng = np.random.default_rng(12345)
    fmts = sweep_formats()
    xs = [H.double_inputs(f, rng, n_random=max(1, (per_format - 160) // 3)) for f in fmts]
    ids = np.concatenate([np.full(len(x), k) for k, x in enumerate(xs)])
    xs = np.concatenate(xs)
    types = [H.cpp_type(f) for f in fmts]
    v, cv = H.run_double(types, ids, xs, vendor)
    o, co = H.run_double(types, ids, xs, H.OURS)
    widths = np.array([f.W for f in fmts])[ids].astype(np.uint64)
    mask = np.where(widths >= 64, np.uint64(2**64 - 1), (np.uint64(1) << widths) - np.uint64(1))
    vv, oo = v[:, 0] & mask, o[:, 0] & mask
    py = np.empty_like(oo)
    for k, f in enumerate(fmts):
        sel = ids == k
        py[sel] = quantize_raw(xs[sel], f).astype(np.uint64)
    py &= mask
    bad = vv != oo
    sm = np.array([f.o == "AP_WRAP_SM" and f.n == 0 and f.q != "AP_TRN" for f in fmts])[ids]
    lines = [
        "Differential sweep, double -> fixed (`T v = x`), raw bits:",
        "",
        f"- {len(fmts)} formats (every Q x O x N in 0..2 and N = W, signed and unsigned, "
        f"at 7 shapes incl. I < 0, I > W, W = 1; 3 formats for each W in 1..64)",
        f"- {len(xs):,} cases; vendor TU compile {cv:.1f} s, ours {co:.1f} s",
        f"- mismatches ours vs vendor: {int(bad.sum())} (all in the documented AP_WRAP_SM "
        f"N = 0 rounding-carry defect: {int((bad & sm).sum())}; outside it: "
        f"{int((bad & ~sm).sum())})",
        f"- mismatches run-time quantiser (Python API) vs compile-time type: {int((py != oo).sum())}",
    ]
    # ops: fixed-to-fixed, products (to 128 bits), sums, negation, to_double, widths
    from test_fixed_vendor import ops_triples

    triples = ops_triples(rng, n_triples)
    ra, rb, oid = [], [], []
    for k, (a, b, _) in enumerate(triples):
        ra.append(H.raw_input(a, rng, 2000))
        rb.append(H.raw_input(b, rng, 2000)[: len(ra[-1])])
        ra[-1] = ra[-1][: len(rb[-1])]
        oid.append(np.full(len(ra[-1]), k))
    ra, rb, oid = np.concatenate(ra), np.concatenate(rb), np.concatenate(oid)
    otypes = [tuple(H.cpp_type(f) for f in t) for t in triples]
    ov, _ = H.run_ops(otypes, oid, ra, rb, vendor)
    oo_, _ = H.run_ops(otypes, oid, ra, rb, H.OURS)
    ops = ("conv", "mul", "add", "sub", "neg", "conv_mul", "dbl_a", "dbl_mul", "widths")
    total = len(ra) * len(ops)
    bad_ops = {k: int((ov[k] != oo_[k]).any(1).sum()) for k in ops}
    lines += [
        "",
        f"Differential sweep, operations: {n_triples} random (a, b, destination) "
        f"format triples, {len(ra):,} operand pairs x {len(ops)} results = {total:,} cases",
        "(assignment a -> d, a*b, a+b, a-b, -a, d = a*b, a.to_double(), (a*b).to_double(), result widths):",
        "",
        "- mismatches: " + ", ".join(f"{k} {v}" for k, v in bad_ops.items()),
    ]
    return lines, len(xs) + total


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "fixed.md")
    ap.add_argument("--sweep-per-format", type=int, default=1300)
    ap.add_argument("--triples", type=int, default=40)
    ap.add_argument("--reps", type=int, default=15, help="timing repeats of the numpy rows")
    ap.add_argument(
        "--timing-only",
        action="store_true",
        help="print the quantisation timing table only (no sweep, no file written)",
    )
    args = ap.parse_args()
    vendor = vendor_ap_types_dir(fetch=True)
    if vendor is None:
        print("error: vendor headers unavailable", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        q = bench_quantise(vendor, tmp, args.reps)
        print("\n".join(q))
        if args.timing_only:
            return 0
        c = bench_compile(vendor, tmp)
        print("\n".join(c))
        s, ncases = bench_sweep(vendor, args.sweep_per_format, args.triples)
        print("\n".join(s))
    cpu = subprocess.run(
        ["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True, text=True
    ).stdout.strip()
    gxx = subprocess.run(["g++", "--version"], capture_output=True, text=True).stdout.split("\n")[0]
    head = [
        "# Fixed-point core benchmark",
        "",
        f"- date: {datetime.date.today()}",
        f"- machine: {cpu}, {platform.machine()}, {platform.system()}",
        f"- compiler: {gxx}; Python {platform.python_version()}",
        f"- command: `python bench/bench_fixed.py --sweep-per-format "
        f"{args.sweep_per_format} --triples {args.triples} --reps {args.reps}`",
        f"- load average at the end (1, 5, 15 min; the machine is shared): "
        f"{', '.join(f'{v:.2f}' for v in os.getloadavg())}",
        f"- total differential cases: {ncases:,}",
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(head + q + [""] + c + [""] + s) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
