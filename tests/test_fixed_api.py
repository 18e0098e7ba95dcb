"""The Python face of the fixed-point core: format parsing, errors, raw forms, known values."""

from __future__ import annotations

import numpy as np
import pytest

from spill_hls.errors import SpillHlsError
from spill_hls.fixed import (
    FixedFormatError,
    Format,
    parse_format,
    quantize,
    quantize_raw,
    raw_to_float,
)


@pytest.mark.parametrize(
    "text, want",
    [
        ("ap_fixed<16,6>", Format(16, 6, True, "AP_TRN", "AP_WRAP", 0)),
        ("ap_fixed< 16 , 6 , AP_RND >", Format(16, 6, True, "AP_RND")),
        ("ap_ufixed<8,-2,AP_RND_CONV,AP_SAT>", Format(8, -2, False, "AP_RND_CONV", "AP_SAT")),
        ("ap_fixed<10,2,AP_RND_CONV,AP_WRAP_SM,1>", Format(10, 2, True, "AP_RND_CONV", "AP_WRAP_SM", 1)),
        ("  ap_fixed<4,9,AP_TRN_ZERO,AP_SAT_SYM,0>  ", Format(4, 9, True, "AP_TRN_ZERO", "AP_SAT_SYM")),
        ("ap_int<8>", Format(8, 8, True, "AP_TRN_ZERO", "AP_WRAP")),
        ("ap_uint<12>", Format(12, 12, False, "AP_TRN_ZERO", "AP_WRAP")),
    ],
)
def test_parse_spellings(text, want):
    assert parse_format(text) == want


@pytest.mark.parametrize(
    "text, words",
    [
        ("ap_ufixed<8,3,AP_RND,AP_WRAP_SM>", "AP_WRAP_SM is not defined for unsigned"),
        ("ap_fixed<16>", "2 to 5 parameters"),
        ("ap_fixed<16,6,AP_RND,AP_SAT,0,1>", "2 to 5 parameters"),
        ("ap_fixed<16,6,AP_ROUND>", "unknown quantisation mode 'AP_ROUND'"),
        ("ap_fixed<16,6,AP_RND,AP_CLAMP>", "unknown overflow mode 'AP_CLAMP'"),
        ("ap_fixed<0,0>", "width W must be between 1 and 128"),
        ("ap_fixed<129,6>", "width W must be between 1 and 128"),
        ("ap_fixed<8,3,AP_RND,AP_WRAP,9>", "saturation bits N"),
        ("ap_fixed<W,6>", "W must be an integer literal"),
        ("ap_fixed<16,6", "not a fixed-point type"),
        ("float", "not a fixed-point type"),
        ("ap_int<8,2>", "one integer parameter"),
    ],
)
def test_parse_errors(text, words):
    with pytest.raises(FixedFormatError) as e:
        parse_format(text)
    assert words in str(e.value)
    assert isinstance(e.value, SpillHlsError) and isinstance(e.value, ValueError)
    assert "\n" not in str(e.value)


def test_format_fields():
    f = parse_format("ap_fixed<16,6,AP_RND,AP_SAT>")
    assert (f.W, f.I, f.F, f.signed, f.q, f.o, f.n) == (16, 6, 10, True, "AP_RND", "AP_SAT", 0)
    assert (f.lsb, f.min, f.max) == (2.0**-10, -32.0, 32.0 - 2.0**-10)
    u = parse_format("ap_ufixed<4,-2>")
    assert (u.lsb, u.min, u.max) == (2.0**-6, 0.0, 15 * 2.0**-6)
    assert parse_format(str(f)) == f
    with pytest.raises(FixedFormatError):
        Format(8, 3, False, "AP_RND", "AP_WRAP_SM")


def test_known_values_every_rounding_mode():
    x = np.array([2.5, 3.5, -2.5, -3.5, 2.25, -2.75])  # ties and non-ties at lsb 1
    want = {
        "AP_RND": [3, 4, -2, -3, 2, -3],
        "AP_RND_ZERO": [2, 3, -2, -3, 2, -3],
        "AP_RND_MIN_INF": [2, 3, -3, -4, 2, -3],
        "AP_RND_INF": [3, 4, -3, -4, 2, -3],
        "AP_RND_CONV": [2, 4, -2, -4, 2, -3],
        "AP_TRN": [2, 3, -3, -4, 2, -3],
        "AP_TRN_ZERO": [2, 3, -2, -3, 2, -2],
    }
    for q, w in want.items():
        assert quantize(x, f"ap_fixed<8,8,{q}>").tolist() == w, q


def test_known_values_every_overflow_mode():
    x = np.array([9.0, -9.0, 8.0, -8.0, 20.0])
    assert quantize(x, "ap_fixed<4,4,AP_TRN,AP_SAT>").tolist() == [7, -8, 7, -8, 7]
    assert quantize(x, "ap_fixed<4,4,AP_TRN,AP_SAT_SYM>").tolist() == [7, -7, 7, -7, 7]
    assert quantize(x, "ap_fixed<4,4,AP_TRN,AP_SAT_ZERO>").tolist() == [0, 0, 0, -8, 0]
    assert quantize(x, "ap_fixed<4,4,AP_TRN,AP_WRAP>").tolist() == [-7, 7, -8, -8, 4]
    assert quantize(x, "ap_fixed<4,4,AP_TRN,AP_WRAP,1>").tolist() == [1, -1, 0, -8, 4]
    assert quantize(x, "ap_fixed<4,4,AP_TRN,AP_WRAP_SM>").tolist() == [6, -8, 7, -8, -5]
    assert quantize([17.0, -1.0], "ap_ufixed<4,4,AP_TRN,AP_WRAP,2>").tolist() == [13, 15]


def test_raw_forms_and_shapes():
    assert quantize_raw([1.5, -1.5], "ap_fixed<8,4>").dtype == np.int64
    r = quantize_raw([-1.0], "ap_ufixed<64,64,AP_TRN,AP_SAT>")
    assert r.dtype == np.uint64 and r.tolist() == [0]
    r = quantize_raw([2.0**64 - 2**11], "ap_ufixed<64,64>")
    assert r.dtype == np.uint64 and int(r[0]) == 2**64 - 2**11
    big = quantize_raw([-1.0, 2.0**70], "ap_fixed<100,90>")
    assert big.dtype == object and big.tolist() == [-(2**10), 2**80]
    x = np.arange(12.0).reshape(3, 4) / 7
    assert quantize(x, "ap_fixed<8,3,AP_RND>").shape == (3, 4)
    assert (
        raw_to_float(quantize_raw(x, "ap_fixed<8,3,AP_RND>"), "ap_fixed<8,3,AP_RND>").tolist()
        == quantize(x, "ap_fixed<8,3,AP_RND>").tolist()
    )


def test_exact_double_decoding():
    # 0.1 is slightly above 0.1; the tie 0.5 * 2^-20 rounded on the exact double, not a float
    assert quantize([0.1], "ap_fixed<64,1,AP_RND>")[0] == 0.1
    assert quantize([2.0**-21, -(2.0**-21)], "ap_fixed<24,4,AP_RND_CONV>").tolist() == [0.0, 0.0]
    assert quantize([3 * 2.0**-21], "ap_fixed<24,4,AP_RND_CONV>").tolist() == [2.0**-19]
    assert quantize([5e-324], "ap_fixed<8,3,AP_RND_INF>").tolist() == [0.0]
