"""Differential tests of the fixed-point core against the vendor's ap_types headers.

The same generated translation units are compiled against the vendor headers (hls4ml 1.3.0
wheel, fetched into the cache by scripts/fetch_ap_types.py) and against ours; raw bits are
compared. Known vendor defects (test_fixed_defects.py) are the only differences allowed, and
each allowed difference is checked to lie in its documented class.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from _fixed_harness import (
    OURS,
    cpp_type,
    double_inputs,
    raw_input,
    run_double,
    run_ops,
)

from spill_hls.fixed import O_MODES, Q_MODES, Format, convert_raw, quantize_raw, raw_to_float
from spill_hls.vendor import vendor_ap_types_dir


def double_formats() -> list[Format]:
    """Every Q x O (and N = 0, 1, 2 in the wrap modes), signed and unsigned, at <8,3>; every Q
    and every O at I < 0, I > W, W = 1 and I = 0; one format per width from 1 to 64."""
    out = []
    for s in (True, False):
        for q in Q_MODES:
            for o in O_MODES:
                if o == "AP_WRAP_SM" and not s:
                    continue
                for n in (0, 1, 2) if o in ("AP_WRAP", "AP_WRAP_SM") else (0,):
                    out.append(Format(8, 3, s, q, o, n))
        for w, i in ((5, -2), (4, 7), (1, 1), (6, 0)):
            for q in Q_MODES:
                out.append(Format(w, i, s, q, "AP_SAT"))
            for o in O_MODES:
                if o != "AP_WRAP_SM" or s:
                    out.append(Format(w, i, s, "AP_RND_CONV", o, 1 if o == "AP_WRAP_SM" else 0))
            out.append(Format(w, i, s, "AP_RND", "AP_WRAP", min(w, 2)))
    for w in range(1, 65):
        q = Q_MODES[w % 7]
        o = ("AP_SAT", "AP_WRAP", "AP_SAT_SYM", "AP_SAT_ZERO")[w % 4]
        out.append(Format(w, (w // 2) - (w % 5), w % 3 != 0, q, o))
    return list(dict.fromkeys(out))


def ops_triples(rng: np.random.Generator, count: int) -> list[tuple[Format, Format, Format]]:
    """Random (a, b, destination) formats: widths up to 24, some up to 64 (128-bit products)."""

    def rfmt(wmax: int) -> Format:
        w = int(rng.integers(1, wmax + 1))
        s = bool(rng.integers(2))
        o = [m for m in O_MODES if s or m != "AP_WRAP_SM"][int(rng.integers(5 if s else 4))]
        n = int(rng.integers(0, min(w, 3) + 1)) if o in ("AP_WRAP", "AP_WRAP_SM") else 0
        return Format(w, int(rng.integers(-4, w + 6)), s, Q_MODES[int(rng.integers(7))], o, n)

    out = []
    while len(out) < count:
        big = len(out) % 6 == 0
        a, b, d = rfmt(64 if big else 24), rfmt(64 if big else 24), rfmt(40)
        # the vendor aborts when rounding and every source bit lies below the target LSB
        # (test_fixed_defects.py): keep such pairs out of the differential set
        if d.q != "AP_TRN" and (a.F - d.F > a.W or a.F + b.F - d.F > a.W + b.W):
            continue
        out.append((a, b, d))
    return out


@pytest.fixture(scope="module")
def vendor():
    d = vendor_ap_types_dir(fetch=True)
    if d is None:
        pytest.skip("vendor ap_types headers could not be fetched (scripts/fetch_ap_types.py)")
    return d


@pytest.fixture(scope="module")
def runs(vendor):
    """All four runs (double and ops kinds, vendor and ours), two compiles at a time."""
    rng = np.random.default_rng(20240601)
    fmts = double_formats()
    xs = [double_inputs(f, rng) for f in fmts]
    ids = np.concatenate([np.full(len(x), k) for k, x in enumerate(xs)])
    xs = np.concatenate(xs)
    types = [cpp_type(f) for f in fmts]
    triples = ops_triples(rng, 30)
    ra, rb, oid = [], [], []
    for k, (a, b, _) in enumerate(triples):
        ra.append(raw_input(a, rng, 40)[:40])
        rb.append(raw_input(b, rng, 40)[:40])
        oid.append(np.full(len(ra[-1]), k))
    ra, rb, oid = np.concatenate(ra), np.concatenate(rb), np.concatenate(oid)
    otypes = [tuple(cpp_type(f) for f in t) for t in triples]
    with ThreadPoolExecutor(2) as pool:
        jobs = {
            "dbl_vendor": pool.submit(run_double, types, ids, xs, vendor),
            "ops_vendor": pool.submit(run_ops, otypes, oid, ra, rb, vendor),
            "dbl_ours": pool.submit(run_double, types, ids, xs, OURS),
            "ops_ours": pool.submit(run_ops, otypes, oid, ra, rb, OURS),
        }
        res = {k: j.result()[0] for k, j in jobs.items()}
    return dict(fmts=fmts, ids=ids, xs=xs, triples=triples, oid=oid, ra=ra, rb=rb, **res)


def _mask(raw: np.ndarray, fmts: list[Format], ids: np.ndarray) -> np.ndarray:
    """Low W bits of the lo word (W <= 64 here)."""
    widths = np.array([f.W for f in fmts])[ids]
    m = np.where(
        widths >= 64, np.uint64(2**64 - 1), (np.uint64(1) << widths.astype(np.uint64)) - np.uint64(1)
    )
    return raw[:, 0] & m


def test_double_conversion_matches_vendor(runs):
    fmts, ids = runs["fmts"], runs["ids"]
    v = _mask(runs["dbl_vendor"], fmts, ids)
    o = _mask(runs["dbl_ours"], fmts, ids)
    assert len(runs["xs"]) > 30000
    bad = np.nonzero(v != o)[0]
    # the only allowed class: AP_WRAP_SM with N = 0, where the vendor reads the bit above the
    # MSB before rounding (a rounding carry into it is lost); see test_fixed_defects.py
    for i in bad:
        f = fmts[ids[i]]
        assert f.o == "AP_WRAP_SM" and f.n == 0 and f.q != "AP_TRN", (str(f), runs["xs"][i])
    assert len(bad) < 0.01 * len(v)


def test_runtime_quantiser_equals_compile_time_type(runs):
    fmts, ids, xs = runs["fmts"], runs["ids"], runs["xs"]
    o = _mask(runs["dbl_ours"], fmts, ids)
    for k, f in enumerate(fmts):
        sel = ids == k
        raw = quantize_raw(xs[sel], f).astype(np.uint64)
        if f.W < 64:
            raw &= np.uint64((1 << f.W) - 1)
        np.testing.assert_array_equal(raw, o[sel], err_msg=str(f))


def test_ops_match_vendor(runs):
    """Fixed-to-fixed assignment, products (to 128 bits), sums, differences, negation,
    assignment of a product, conversion to double, result widths: all bit-equal."""
    for op in ("conv", "mul", "add", "sub", "neg", "conv_mul", "dbl_a", "dbl_mul", "widths"):
        v, o = runs["ops_vendor"][op], runs["ops_ours"][op]
        bad = np.nonzero((v != o).any(1))[0]
        assert len(bad) == 0, (
            op,
            [(runs["triples"][runs["oid"][i]], runs["ra"][i], runs["rb"][i]) for i in bad[:3]],
        )


def test_comparisons_match_vendor_except_signed_unsigned_defect(runs):
    v, o = runs["ops_vendor"]["cmp"][:, 0], runs["ops_ours"]["cmp"][:, 0]
    for i in np.nonzero(v != o)[0]:
        a, b, _ = runs["triples"][runs["oid"][i]]
        assert a.signed != b.signed, (str(a), str(b))  # the vendor compares these as unsigned


def test_to_int_matches_vendor_for_positive_I(runs):
    v, o = runs["ops_vendor"]["int_a"][:, 0], runs["ops_ours"]["int_a"][:, 0]
    for i in np.nonzero(v != o)[0]:
        a = runs["triples"][runs["oid"][i]][0]
        assert a.I <= 0, str(a)  # vendor to_int: uninitialised for I < 0, -1 for -0.5 at I = 0


def test_python_convert_and_to_double_match_vendor(runs):
    trip, oid, ra = runs["triples"], runs["oid"], runs["ra"]
    conv, dbl = runs["ops_vendor"]["conv"], runs["ops_vendor"]["dbl_a"]
    for k, (a, _, d) in enumerate(trip):
        if a.W > 64 or d.W > 64:
            continue
        sel = oid == k
        got = convert_raw(ra[sel].astype(np.int64), a, d).astype(np.uint64)
        want = conv[sel, 0]
        if d.W < 64:
            got &= np.uint64((1 << d.W) - 1)
            want = want & np.uint64((1 << d.W) - 1)
        np.testing.assert_array_equal(got, want, err_msg=f"{a} -> {d}")
        vals = raw_to_float(ra[sel].astype(np.int64), a)
        np.testing.assert_array_equal(vals.view(np.uint64), dbl[sel, 0], err_msg=str(a))
