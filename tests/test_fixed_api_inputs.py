"""The quantize API refuses inputs it would otherwise convert silently and wrongly (reliability
review D23); what it accepts keeps its exact semantics."""

from __future__ import annotations

import numpy as np
import pytest

from spill_hls.fixed import convert_raw, quantize, quantize_raw, raw_to_float

F = "ap_fixed<16,6,AP_RND,AP_SAT>"


@pytest.mark.parametrize(
    "x, error",
    [
        (np.array([0.5, None], dtype=object), TypeError),  # None -> 0
        (np.ma.masked_array([1.0, 2.0], mask=[False, True]), TypeError),  # mask ignored
        (np.array([1 + 2j]), TypeError),  # imaginary part dropped
        (np.array(["2020-01-01"], dtype="datetime64[D]"), TypeError),  # saturated
        (np.zeros(2, dtype=[("a", "f8"), ("b", "i4")]), TypeError),  # structured -> 0
        (np.array([2**62 + 1], dtype=np.int64), ValueError),  # rounded through double
    ],
)
def test_questionable_inputs_refused(x, error):
    for fn in (quantize, quantize_raw):
        with pytest.raises(error):
            fn(x, "ap_fixed<64,64>" if x.dtype.kind == "i" else F)


def test_accepted_inputs_unchanged():
    assert quantize(np.array(["0.1", "-3.14159"]), F).tolist() == quantize([0.1, -3.14159], F).tolist()
    assert quantize_raw(np.array([2**53], dtype=np.int64), "ap_fixed<64,64>").tolist() == [2**53]
    assert quantize_raw([True, False], F).tolist() == [1024, 0]
    x = np.arange(10, dtype=np.float64)[::2]  # non-contiguous
    assert quantize(x, F).tolist() == quantize(x.copy(), F).tolist()


def test_huge_broadcast_is_a_memory_error():
    """D23: a 10^10-element broadcast raised pybind's TypeError."""
    with pytest.raises(MemoryError):
        quantize(np.broadcast_to(np.float64(1.0), (10**12,)), F)


@pytest.mark.parametrize("fn", [lambda r: raw_to_float(r, F), lambda r: convert_raw(r, F, F)])
def test_raw_words_must_be_in_range_integers(fn):
    for bad in ([70000], [65536], [-40000], [1.9], [1.7, -1.7], np.array(["1"])):
        with pytest.raises((TypeError, ValueError)):
            fn(bad)
    assert list(raw_to_float([32767, -32768, 2.0], F)) == [32767 / 1024, -32, 2 / 1024]
    assert list(raw_to_float([65535], F)) == [-1 / 1024]  # the 16-bit pattern of -1 is a word too


def test_64_bit_unsigned_words_round_trip():
    u = "ap_ufixed<64,64>"
    raw = quantize_raw([2.0**63, 1.0], u)
    assert raw.dtype == np.uint64 and raw_to_float(raw, u).tolist() == [2.0**63, 1.0]
