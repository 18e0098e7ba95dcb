"""spill_hls.ir.precision: one typed precision, parsed once with ASCII decimal literals (D8),
compared by value, rendered canonically, and bounded by what the backends carry (D9)."""

from __future__ import annotations

import pytest
from _cli import one_error_line, run_cli
from hypothesis import given, settings
from hypothesis import strategies as st

from spill_hls.errors import SpillHlsError
from spill_hls.fixed import O_MODES, Q_MODES, FixedFormatError, parse_format
from spill_hls.ir.precision import MAX_EXPONENT, MAX_WIDTH, Precision, canonical


@pytest.mark.parametrize(
    "text, why",
    [
        ("ap_fixed<020,6,AP_RND,AP_SAT>", "octal"),  # C++ reads 16 bits, int() read 20
        ("ap_fixed<010,04>", "octal"),
        ("ap_fixed<\u0661\u0666,6>", "ASCII decimal digits only"),  # Arabic-Indic digits
        ("ap_fixed<\uff11\uff16,6>", "ASCII decimal digits only"),  # full-width digits
        ("ap_fixed<16,99999999999>", "out of range"),
        ("ap_fixed<" + "9" * 5000 + ",6>", "out of range"),
        ("ap_fixed<16,6,AP_RND,AP_SAT,00>", "octal"),
    ],
)
def test_parse_format_reads_only_ascii_decimal_literals(text, why):
    with pytest.raises(FixedFormatError) as e:
        parse_format(text)
    assert why in str(e.value) and "\n" not in str(e.value) and len(str(e.value)) < 200


@pytest.mark.parametrize(
    "a, b",
    [
        ("ap_fixed<16,6,AP_RND,AP_SAT,0>", "ap_fixed<16,6,AP_RND,AP_SAT>"),
        ("ap_fixed<16, 6, AP_TRN, AP_WRAP>", "ap_fixed<16,6>"),
        ("ap_ufixed<8,+2,AP_RND,AP_WRAP,0>", "ap_ufixed<8,2,AP_RND>"),
    ],
)
def test_two_spellings_are_one_precision(a, b):
    assert Precision.parse(a) == Precision.parse(b)
    assert hash(Precision.parse(a)) == hash(Precision.parse(b))
    assert canonical(a) == canonical(b) == b


def test_canonical_spelling_keeps_what_differs_from_the_defaults():
    assert canonical("ap_fixed<8,3,AP_TRN,AP_WRAP,2>") == "ap_fixed<8,3,AP_TRN,AP_WRAP,2>"
    assert canonical("ap_fixed<8,3,AP_TRN,AP_SAT>") == "ap_fixed<8,3,AP_TRN,AP_SAT>"
    p = Precision.parse("ap_fixed<16,6,AP_RND,AP_SAT>")
    assert (p.width, p.integer, p.frac, p.signed, p.lsb) == (16, 6, 10, True, 2.0**-10)
    assert (p.raw_min, p.raw_max, p.min_value, p.max_value) == (-32768, 32767, -32.0, 32767 / 1024)
    assert p.rounds and p.saturates
    assert str(p.with_modes("AP_TRN", "AP_WRAP")) == "ap_fixed<16,6>"


@pytest.mark.parametrize(
    "text, limit",
    [
        ("ap_fixed<128,64>", f"wider than {MAX_WIDTH} bits"),
        ("ap_fixed<65,8>", f"wider than {MAX_WIDTH} bits"),
        ("ap_fixed<16,-200,AP_RND,AP_SAT>", f"+-{MAX_EXPONENT}"),
        ("ap_fixed<8,4000>", f"+-{MAX_EXPONENT}"),
        ("ap_int<8>", "expected ap_fixed"),
        ("float", "expected ap_fixed"),
    ],
)
def test_precision_refuses_what_the_backends_cannot_carry(text, limit):
    with pytest.raises(SpillHlsError) as e:
        Precision.parse(text)
    assert limit in str(e.value) and "\n" not in str(e.value)


def test_octal_precision_refused_by_convert(capsys, tmp_path):
    """D8: was accepted, C++ read W=16 where the emulator read W=20 (verify failed or PASSed blind)."""
    line = one_error_line(
        capsys,
        "convert",
        "builtin:gru16",
        "--precision",
        "ap_fixed<020,6,AP_RND,AP_SAT>",
        "-o",
        tmp_path / "oct",
    )
    assert "octal" in line
    line = one_error_line(
        capsys, "convert", "builtin:gru16", "--precision", "ap_fixed<\u0661\u0666,6>", "-o", tmp_path / "ar"
    )
    assert "ASCII" in line


@pytest.mark.parametrize(
    "text",
    [
        "ap_fixed<16,99999999999>",
        "ap_fixed<" + "9" * 5000 + ",6>",
        "ap_fixed<16,6,AP_RND,AP_SAT,99999999999>",
    ],
)
def test_huge_literals_are_one_line_at_convert_and_in_quantize(capsys, tmp_path, text):
    """D15/D23: convert --precision gave a pybind TypeError or an int-digits ValueError traceback,
    and quantize() raised TypeError/ValueError instead of FixedFormatError."""
    from spill_hls.fixed import quantize

    line = one_error_line(capsys, "convert", "builtin:pid", "--precision", text, "-o", tmp_path / "x")
    assert "out of range" in line and len(line) < 300
    cfg = tmp_path / "p.yaml"
    cfg.write_text(f'Model:\n  Precision: "{text}"\n')
    line = one_error_line(capsys, "convert", "builtin:pid", "--config", cfg, "-o", tmp_path / "y")
    assert "out of range" in line
    with pytest.raises(FixedFormatError, match="out of range"):
        quantize([1.0], text)


@pytest.mark.parametrize(
    "yaml, needle",
    [
        ("LayerName:\n  cell:\n    Precision:\n      activation: ap_fixed<16,-200,AP_RND,AP_SAT>\n", "+-60"),
        ("LayerName:\n  cell:\n    Precision:\n      accum: ap_fixed<128,64>\n", "64 bits"),
    ],
)
def test_unrepresentable_precisions_refused_at_convert(capsys, tmp_path, yaml, needle):
    """D9: these converted, then the emulator ran into UB (shift by 216) or verify gave a traceback."""
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml)
    assert needle in one_error_line(capsys, "convert", "builtin:gru16", "--config", cfg, "-o", tmp_path / "p")


def test_spellings_of_one_type_share_a_precision(capsys, tmp_path):
    """Two spellings of one type used to be refused as 'must share one precision'; the canonical
    spelling is what reaches C++."""
    cfg = tmp_path / "c.yaml"
    cfg.write_text(
        "LayerName:\n  embed_error:\n    Precision: {activation: 'ap_fixed<16,6,AP_RND,AP_SAT>'}\n"
        "  embed_action:\n    Precision: {activation: 'ap_fixed< 16, 6, AP_RND, AP_SAT, 0>'}\n"
    )
    code, _, err = run_cli(capsys, "convert", "builtin:gru16", "--config", cfg, "-o", tmp_path / "p")
    assert code == 0, err
    text = (tmp_path / "p" / "firmware" / "parameters.h").read_text()
    assert "typedef ap_fixed<16,6,AP_RND,AP_SAT> embed_action_out_t;" in text
    assert "AP_SAT,0>" not in text and "< 16" not in text


_PARAM = st.one_of(
    st.integers(-5000, 5000).map(str),
    st.sampled_from(Q_MODES + O_MODES + ("", " ", "0x10", "016", "+3", "-0", "1e3", "\u0661", "\uff11")),
    st.text(max_size=6),
)
_TEXT = st.one_of(
    st.builds(
        lambda k, ps: f"{k}<{','.join(ps)}>",
        st.sampled_from(["ap_fixed", "ap_ufixed", "ap_int", "ap_uint", "ap_fixedx", " ap_fixed "]),
        st.lists(_PARAM, max_size=7),
    ),
    st.text(max_size=40),
)


@settings(max_examples=400, deadline=None)
@given(_TEXT)
def test_fuzz_parse_format_and_precision(text):
    """Either a valid object whose canonical spelling parses back to it, or one-line errors."""
    try:
        f = parse_format(text)
    except FixedFormatError as exc:
        assert "\n" not in str(exc)
    else:
        assert parse_format(str(f)) == f and str(f).isascii()
    try:
        p = Precision.parse(text)
    except SpillHlsError as exc:
        assert "\n" not in str(exc)
    else:
        assert Precision.parse(str(p)) == p and p.width <= MAX_WIDTH
