"""The fast path of the numpy quantiser (cpp/fixed/fast.hpp) against the general exact path:
bit-identical raw integers and values for every Q x O (and N) mode on formats of many shapes,
on random values and on the edge cases (ties, range edges, +-0, subnormals, huge, NaN, inf)."""

from __future__ import annotations

import numpy as np
import pytest
from spill_hls._core import fixed as _fx

from spill_hls.fixed import O_MODES, Q_MODES, Format, quantize, quantize_raw

# (W, I): the common shape, I < 0, I > W, W = 1, the widest fast W, F near both ends of the
# fast range (|F| <= 1022, where 2^F and 2^-F are normal doubles) and F < 0 (scaling underflows)
FAST_SHAPES = [
    (16, 6),
    (8, 3),
    (1, 1),
    (1, 0),
    (5, -2),
    (4, 7),
    (13, 13),
    (53, 20),
    (53, 53),
    (52, 0),
    (40, -900),
    (30, 1000),
    (12, 1034),
    (10, -1012),
]
SLOW_SHAPES = [(54, 20), (64, 20), (100, 90), (10, -1013), (12, 1035)]


def formats(shapes: list[tuple[int, int]]) -> list[Format]:
    out = []
    for w, i in shapes:
        for s in (True, False):
            for q in Q_MODES:
                for o in O_MODES:
                    if o == "AP_WRAP_SM" and not s:
                        continue
                    ns = sorted({0, 1, 2, w} & set(range(w + 1))) if o in ("AP_WRAP", "AP_WRAP_SM") else [0]
                    out += [Format(w, i, s, q, o, n) for n in ns]
    return out


def values(f: Format, rng: np.random.Generator, n_random: int = 600) -> np.ndarray:
    """Edge cases of format f and random doubles: bit patterns, and values at its scale."""
    with np.errstate(over="ignore"):
        return _values(f, rng, n_random)


def _values(f: Format, rng: np.random.Generator, n_random: int) -> np.ndarray:
    lsb = np.ldexp(1.0, -f.F)
    tiny = np.array([5e-324, 2.2250738585072014e-308, 2.225073858507201e-308, 1e-300])
    special = np.array(
        [
            0.0,
            1.0,
            1e308,
            np.finfo(float).max,
            np.inf,
            np.nan,
            2.0**62,
            2.0**63,
            2.0**61,
            2.0**53 + 2,
            2.0**52 + 1,
        ]
    )
    kmin, kmax = (-(2.0 ** (f.W - 1)), 2.0 ** (f.W - 1) - 1) if f.signed else (0.0, 2.0**f.W - 1)
    k = np.concatenate(
        [
            np.arange(-4.0, 5.0),
            kmin + np.arange(-3.0, 4.0),
            kmax + np.arange(-3.0, 4.0),
            [kmax / 2, kmin / 2, 2 * kmax, 2 * kmin],
        ]
    )
    frac = np.array([0.0, 0.5, 0.25, 0.75, -0.5])
    at = ((k[:, None] + frac[None, :]) * lsb).ravel()  # integers, ties, non-ties, edges
    ties = np.concatenate([(k + 0.5) * lsb, (k + 1.5) * lsb])
    near = np.concatenate([np.nextafter(ties, np.inf), np.nextafter(ties, -np.inf)])
    scaled = np.ldexp(
        rng.uniform(-1, 1, n_random), rng.integers(-60, 8, n_random) + f.I
    )  # around the format's range
    bits = rng.integers(-(2**63), 2**63 - 1, n_random, dtype=np.int64).view(np.float64)
    mag = np.concatenate([tiny, special, at, ties, near, scaled, tiny * lsb, special * lsb])
    return np.concatenate([mag, -mag, bits])


def test_fast_path_is_selected():
    """The fast path is taken exactly where documented (else the identity test proves nothing)."""
    for f in formats(FAST_SHAPES):
        assert _fx.fast_format(f.spec), f
    for f in formats(SLOW_SHAPES):
        assert not _fx.fast_format(f.spec), f


@pytest.mark.parametrize("shape", FAST_SHAPES, ids=str)
def test_fast_equals_general(shape):
    rng = np.random.default_rng([shape[0], shape[1] + 5000])
    for f in formats([shape]):
        x = values(f, rng)
        fast = _fx.quantize_raw(x, f.spec)
        slow = _fx.quantize_raw(x, f.spec, general=True)
        bad = np.flatnonzero(fast != slow)
        assert bad.size == 0, (
            f"{f}: x={x[bad[:5]].tolist()} fast={fast[bad[:5]].tolist()} general={slow[bad[:5]].tolist()}"
        )
        v_fast = _fx.quantize(x, f.spec).view(np.int64)  # the bits: +-0 and NaN compared too
        v_slow = _fx.quantize(x, f.spec, general=True).view(np.int64)
        bad = np.flatnonzero(v_fast != v_slow)
        assert bad.size == 0, f"{f}: values differ at x={x[bad[:5]].tolist()}"


def test_inputs_and_outputs():
    """Any array-like input; a new array out; C-contiguous float64 is read in place."""
    f = "ap_fixed<16,6,AP_RND,AP_SAT>"
    x = np.linspace(-40, 40, 101)
    q = quantize(x, f)
    assert q is not x and not np.shares_memory(q, x) and q.dtype == np.float64
    assert quantize(x[::2], f).tolist() == q[::2].tolist()  # strided view
    assert (
        quantize(x.astype(np.float32), f).tolist()
        == quantize(x.astype(np.float32).astype(np.float64), f).tolist()
    )
    assert quantize(x.tolist(), f).tolist() == q.tolist()
    assert quantize(np.asfortranarray(x.reshape(1, 101).repeat(3, 0)), f).tolist() == [q.tolist()] * 3
    r = quantize_raw(x.reshape(101, 1), f)
    assert r.shape == (101, 1) and r.dtype == np.int64 and r.ravel().tolist() == (q * 1024).tolist()
    assert quantize(np.empty(0), f).shape == (0,)
