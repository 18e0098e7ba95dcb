"""Property tests (hypothesis): the run-time quantiser (Python API) against the compile-time
type (our ap_fixed.h, compiled once for a set of formats), and laws any quantiser must obey."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from _fixed_harness import DBL_REC, OURS, _compile, _run, cpp_type, double_source
from hypothesis import given, settings
from hypothesis import strategies as st

from spill_hls.fixed import O_MODES, Q_MODES, Format, quantize, quantize_raw

FORMATS = [
    Format(w, i, s, q, o, n)
    for (w, i) in ((1, 1), (7, 3), (12, -3), (5, 9), (33, 17), (64, 20))
    for s in (True, False)
    for q, o, n in (
        ("AP_RND_CONV", "AP_SAT", 0),
        ("AP_TRN", "AP_WRAP", 0),
        ("AP_RND_INF", "AP_SAT_SYM", 0),
        ("AP_TRN_ZERO", "AP_WRAP", 1),
        ("AP_RND_MIN_INF", "AP_WRAP_SM" if s else "AP_SAT_ZERO", 0),
        ("AP_RND_ZERO", "AP_WRAP_SM" if s else "AP_WRAP", 1 if s else 0),
    )
]

doubles = st.floats(allow_nan=False, allow_infinity=True, width=64)


@pytest.fixture(scope="module")
def harness():
    with tempfile.TemporaryDirectory() as tmp:
        w = Path(tmp)
        built = _compile(double_source([cpp_type(f) for f in FORMATS]), OURS, w, "props")

        def run(k: int, xs: list[float]) -> np.ndarray:
            rec = np.zeros(len(xs), DBL_REC)
            rec["id"], rec["x"] = k, xs
            return _run(built, rec, w, 2)[:, 0]

        yield run


@settings(max_examples=60, deadline=None)
@given(
    k=st.integers(0, len(FORMATS) - 1),
    xs=st.lists(doubles, min_size=1, max_size=40),
    scale=st.integers(-30, 30),
)
def test_runtime_equals_compile_time(harness, k, xs, scale):
    f = FORMATS[k]
    with np.errstate(over="ignore", invalid="ignore"):
        x = np.array(xs) * 2.0 ** (scale - f.F)  # most values near the format's own scale
    x = np.where(np.isnan(x), 0.0, x)
    got = quantize_raw(x, f).astype(np.uint64)
    if f.W < 64:
        got &= np.uint64((1 << f.W) - 1)
    want = harness(k, list(x))
    if f.W < 64:
        want &= np.uint64((1 << f.W) - 1)
    np.testing.assert_array_equal(got, want, err_msg=str(f))


formats = st.builds(
    lambda w, di, s, q, o, n: Format(
        w,
        w + di,
        s,
        q,
        o if (s or o != "AP_WRAP_SM") else "AP_WRAP",
        min(n, w) if o in ("AP_WRAP", "AP_WRAP_SM") else 0,
    ),
    st.integers(1, 53),
    st.integers(-20, 20),
    st.booleans(),
    st.sampled_from(Q_MODES),
    st.sampled_from(O_MODES),
    st.integers(0, 3),
)


@settings(max_examples=200, deadline=None)
@given(f=formats, xs=st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=30))
def test_laws(f, xs):
    x = np.array(xs) * f.lsb * 2.0 ** (f.W // 2)
    q = quantize(x, f)
    # idempotent: a represented value is kept
    np.testing.assert_array_equal(quantize(q, f), q)
    assert np.all((q >= f.min) & (q <= f.max))
    inside = (x >= f.min) & (x <= f.max - f.lsb)
    err = np.abs(q - x)[inside]
    bound = f.lsb if f.q in ("AP_TRN", "AP_TRN_ZERO") else f.lsb / 2
    assert np.all(err <= bound)
    if f.o in ("AP_SAT", "AP_SAT_SYM"):  # saturating quantisers are monotone
        order = np.argsort(x, kind="stable")
        assert np.all(np.diff(q[order]) >= 0)
    # odd symmetry; for W = 1 AP_SAT_SYM's lower rail is -1 (= min | 1), as the vendor's
    if (
        f.signed
        and f.W > 1
        and f.o == "AP_SAT_SYM"
        and f.q in ("AP_RND_ZERO", "AP_RND_INF", "AP_RND_CONV", "AP_TRN_ZERO")
    ):
        np.testing.assert_array_equal(quantize(-x, f), -q)  # symmetric modes are odd
