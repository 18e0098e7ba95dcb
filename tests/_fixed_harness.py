"""Differential harness: generated C++ translation units run against the vendor's ap_types
headers and against ours, raw bits out. Shared by tests/test_fixed_vendor.py and bench/.

Few translation units: every case of a kind goes into one TU that dispatches on a case id,
and the values travel through binary files (not literals), so compile time is set by the
number of distinct types only.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spill_hls.fixed import Format

OURS = Path(__file__).resolve().parents[1] / "cpp" / "ap_types"

# One record of the double kind: case id, value.  One of the ops kind: id, raw a, raw b.
DBL_REC = np.dtype([("id", "<i4"), ("pad", "<i4"), ("x", "<f8")])
OPS_REC = np.dtype([("id", "<i4"), ("pad", "<i4"), ("a", "<u8"), ("b", "<u8")])
OPS_OUT = ["conv", "mul", "add", "sub", "neg", "conv_mul", "dbl_a", "dbl_mul", "cmp", "int_a", "widths"]

_PRELUDE = r"""
#include "ap_fixed.h"
#include <cstdio>
#include <cstring>
#include <cstdlib>
typedef unsigned long long u64;
template <class T> static void put(const T& v, u64* o) {
  const int W = T::width;
  o[0] = v.range(W > 64 ? 63 : W - 1, 0).to_uint64();
  o[1] = W > 64 ? (u64)v.range(W - 1, 64).to_uint64() : 0;
}
static void putd(double d, u64* o) { std::memcpy(o, &d, 8); o[1] = 0; }
template <class T> static T make(u64 raw) { T v; v.range(T::width - 1, 0) = raw; return v; }
template <class T> static u64 wi() { return (u64)(unsigned)T::width << 32 | (unsigned)(T::iwidth + 100000); }
static void* slurp(const char* p, long* n) {
  FILE* f = std::fopen(p, "rb"); std::fseek(f, 0, SEEK_END); *n = std::ftell(f);
  std::fseek(f, 0, SEEK_SET); void* b = std::malloc(*n + 1); if (std::fread(b, 1, *n, f)) {}
  std::fclose(f); return b;
}
"""

_DBL_MAIN = r"""
template <class T> static void q(double x, u64* o) { T v = x; put(v, o); }
struct Rec { int id, pad; double x; };
int main(int, char** argv) {
  long n; Rec* r = (Rec*)slurp(argv[1], &n); n /= sizeof(Rec);
  u64* out = (u64*)std::malloc(16 * (n + 1));
  for (long i = 0; i < n; ++i) switch (r[i].id) {
%CASES%
    default: return 3;
  }
  FILE* f = std::fopen(argv[2], "wb"); std::fwrite(out, 16, n, f); std::fclose(f);
  return 0;
}
"""

_OPS_MAIN = r"""
template <class A, class B, class D> static void ops(u64 ra, u64 rb, u64* o) {
  A a = make<A>(ra); B b = make<B>(rb);
  D d = a; put(d, o); put(a * b, o + 2); put(a + b, o + 4); put(a - b, o + 6); put(-a, o + 8);
  D dm = a * b; put(dm, o + 10); putd(a.to_double(), o + 12); putd((a * b).to_double(), o + 14);
  o[16] = (a < b) | (a == b) << 1 | (a > b) << 2 | (a <= b) << 3 | (a != b) << 4; o[17] = 0;
  o[18] = (u64)(long long)a.to_int(); o[19] = 0;
  o[20] = wi<decltype(a * b)>(); o[21] = wi<decltype(a + b)>() ^ wi<decltype(a - b)>() << 1
          ^ wi<decltype(-a)>() << 2;
}
struct Rec { int id, pad; u64 a, b; };
int main(int, char** argv) {
  long n; Rec* r = (Rec*)slurp(argv[1], &n); n /= sizeof(Rec);
  u64* out = (u64*)std::malloc(8 * 22 * (n + 1));
  for (long i = 0; i < n; ++i) switch (r[i].id) {
%CASES%
    default: return 3;
  }
  FILE* f = std::fopen(argv[2], "wb"); std::fwrite(out, 8 * 22, n, f); std::fclose(f);
  return 0;
}
"""


def cpp_type(f: Format) -> str:
    """The C++ spelling of a format."""
    base = "ap_fixed" if f.signed else "ap_ufixed"
    return f"{base}<{f.W},{f.I},{f.q},{f.o},{f.n}>"


@dataclass
class Built:
    """A compiled harness executable."""

    exe: Path
    compile_s: float


def _compile(src: str, include: Path, workdir: Path, name: str) -> Built:
    import time

    cpp = workdir / f"{name}.cpp"
    exe = workdir / name
    cpp.write_text(src)
    t0 = time.perf_counter()
    subprocess.run(
        ["g++", "-std=c++17", "-O1", "-w", f"-I{include}", str(cpp), "-o", str(exe)],
        check=True,
        capture_output=True,
        text=True,
        timeout=900,
    )
    return Built(exe, time.perf_counter() - t0)


def double_source(types: list[str]) -> str:
    cases = "\n".join(f"    case {k}: q<{t} >(r[i].x, out + 2 * i); break;" for k, t in enumerate(types))
    return _PRELUDE + _DBL_MAIN.replace("%CASES%", cases)


def ops_source(triples: list[tuple[str, str, str]]) -> str:
    cases = "\n".join(
        f"    case {k}: ops<{a}, {b}, {d} >(r[i].a, r[i].b, out + 22 * i); break;"
        for k, (a, b, d) in enumerate(triples)
    )
    return _PRELUDE + _OPS_MAIN.replace("%CASES%", cases)


def _run(built: Built, records: np.ndarray, workdir: Path, width: int) -> np.ndarray:
    fin, fout = workdir / "in.bin", workdir / "out.bin"
    records.tofile(fin)
    subprocess.run([str(built.exe), str(fin), str(fout)], check=True, timeout=900)
    return np.fromfile(fout, dtype="<u8").reshape(len(records), width)


def run_double(
    types: list[str], ids: np.ndarray, xs: np.ndarray, include: Path, workdir: Path | None = None
) -> tuple[np.ndarray, float]:
    """Raw bits (n, 2: lo, hi) of `T v = x` for each (id, x), T = types[id]; and compile time."""
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        w = Path(tmp)
        built = _compile(double_source(types), include, w, "dbl")
        rec = np.zeros(len(xs), DBL_REC)
        rec["id"], rec["x"] = ids, xs
        return _run(built, rec, w, 2), built.compile_s


def run_ops(
    triples: list[tuple[str, str, str]],
    ids: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    include: Path,
    workdir: Path | None = None,
) -> tuple[dict[str, np.ndarray], float]:
    """Per op of OPS_OUT: (n, 2) raw words for each (id, raw a, raw b); and compile time."""
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        w = Path(tmp)
        built = _compile(ops_source(triples), include, w, "ops")
        rec = np.zeros(len(a), OPS_REC)
        rec["id"], rec["a"], rec["b"] = ids, a.astype(np.uint64), b.astype(np.uint64)
        out = _run(built, rec, w, 22)
        return {k: out[:, 2 * j : 2 * j + 2] for j, k in enumerate(OPS_OUT)}, built.compile_s


def double_inputs(f: Format, rng: np.random.Generator, n_random: int = 24) -> np.ndarray:
    """Doubles that probe format f: ties, grid points and their neighbours, range edges, values
    far out of range, specials, and random values."""
    lsb = 2.0**-f.F
    ks = [
        -3,
        -2,
        -1,
        0,
        1,
        2,
        3,
        f.raw_min - 2,
        f.raw_min - 1,
        f.raw_min,
        f.raw_min + 1,
        f.raw_max - 1,
        f.raw_max,
        f.raw_max + 1,
        f.raw_max + 2,
        2 * f.raw_max + 1,
        -2 * f.raw_max - 1,
    ]
    xs = []
    for k in ks:
        for frac in (0.0, 0.25, 0.5, 0.75, -0.25, -0.5):
            xs.append((k + frac) * lsb)
        x = float(k) * lsb
        xs += [np.nextafter(x, np.inf), np.nextafter(x, -np.inf)]
    span = max(abs(f.min), abs(f.max), lsb)
    xs += [
        0.0,
        -0.0,
        5e-324,
        -5e-324,
        1e-300,
        -1e-300,
        1e300,
        -1e300,
        np.inf,
        -np.inf,
        lsb / 4,
        -lsb / 4,
        lsb / 2,
        -lsb / 2,
        lsb * 0.5000001,
        -lsb * 0.5000001,
    ]
    xs += list(rng.uniform(-1.5 * span, 1.5 * span, n_random))
    top = float(4 * max(f.raw_max, 1))
    grid = np.floor(rng.uniform(-top, top, n_random))
    xs += list((grid + rng.choice([0.0, 0.5, 0.25, 0.75], n_random)) * lsb)
    xs += list(rng.standard_normal(n_random) * 2.0 ** rng.integers(-80, 80, n_random))
    return np.array(xs, dtype=np.float64)


def raw_input(f: Format, rng: np.random.Generator, n: int) -> np.ndarray:
    """Raw bit patterns of format f (uint64): edges and random."""
    edges = [0, 1, 2, f.raw_max, f.raw_max - 1, f.raw_min, f.raw_min + 1, -1, -2]
    r = [e & ((1 << f.W) - 1) for e in edges]
    r += [int(v) for v in rng.integers(0, 2 ** min(f.W, 63), n - len(r), dtype=np.uint64)]
    if f.W == 64:
        r += [int(v) | (1 << 63) for v in rng.integers(0, 2**63, 4, dtype=np.uint64)]
    return np.array([v & ((1 << f.W) - 1) for v in r], dtype=np.uint64)


def jobs() -> int:
    return max(1, min(2, os.cpu_count() or 1))
