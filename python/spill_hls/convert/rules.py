"""The converter's precision rules, in one place: the defaults, and how every precision a config
leaves unset derives from them. The YAML config (precision.py), the frontend and autotune read
them here, so a changed default moves all three.

- a class left unset takes the default precision, except: `table` keeps the default's width with
  2 integer bits (sigmoid and tanh lie in [-1, 1]); `output` keeps its fraction bits with at least
  8 integer bits (the 80 A rail); the final layer's result takes the output precision;
- an accumulator left unset is exact: wide enough for every sum it holds, so it can neither round
  nor overflow, capped at 64 bits (then it rounds, with a warning);
- the PID's integrator (class `state` left unset) gets the integer bits its limit needs, and the
  difference e - prev_e is exact (one bit wider than the input).
"""

from __future__ import annotations

import math

from spill_hls.ir.precision import Precision

#: The precision classes of a config, `default` first.
CLASSES = ("default", "input", "weight", "bias", "accum", "activation", "table", "state", "output")
DEFAULT_PRECISION = "ap_fixed<16,6,AP_RND,AP_SAT>"
DEFAULT_PART = "xcu50-fsvh2104-2-e"
#: The part of each backend when none is given: an Alveo U50 for Vitis; for oneAPI, the Arria 10
#: SX 660 of Intel's Arria 10 SoC development kit (the family of Fermilab's READS and Mu2e
#: AC-dipole systems).
DEFAULT_PARTS = {"vitis": DEFAULT_PART, "oneapi": "10AS066N3F40E2SG", "rtl": DEFAULT_PART}
DEFAULT_CLOCK_NS = 5.0
#: (size, range) of each activation table.
DEFAULT_TABLES = {"sigmoid": (1024, 8.0), "tanh": (1024, 4.0)}
MAX_ACCUM_WIDTH = 64
#: Integer bits of the table values (signed: [-2, 2) holds [-1, 1]).
TABLE_INTEGER = 2
#: The fewest integer bits of the output word: signed, it must reach the 80 A rail.
OUTPUT_MIN_INTEGER = 8


def class_precision(cls: str, default: str | Precision) -> Precision:
    """The precision of a class (other than accum) that the config leaves unset, in the default's
    family (an ac_fixed default gives ac_fixed tables and output)."""
    d = Precision.parse(default)
    if cls == "table":
        return Precision.of(True, d.width, TABLE_INTEGER, d.quant, d.overflow, family=d.family)
    if cls == "output":
        integer = max(d.integer, OUTPUT_MIN_INTEGER)
        return Precision.of(True, d.frac + integer, integer, d.quant, d.overflow, family=d.family)
    return d


def min_table_size(range_: float) -> int:
    """The smallest table over [-range, range): one entry per unit step at least (size >= 2 * range)."""
    return math.ceil(2 * range_)


# ----- accumulators
#: n products a * b of each (a, b, n) ...
Product = tuple[Precision, Precision, int]
#: ... plus a bias (or None): one sum an accumulator holds.
Sum = tuple[list[Product], Precision | None]


def exact_accum(products: list[Product], bias: Precision | None) -> tuple[int, int]:
    """(width, integer bits) of a sum that holds `n` products a*b of each (a, b, n), plus a bias, exactly."""
    frac, integer, terms = 0, 1, 0
    for a, b, n in products:
        frac = max(frac, a.frac + b.frac)
        integer = max(integer, a.integer + b.integer)
        terms += n
    if bias is not None:
        frac, integer, terms = max(frac, bias.frac), max(integer, bias.integer), terms + 1
    integer += math.ceil(math.log2(max(terms, 1))) if terms > 1 else 0
    return frac + integer, integer


def accum_precision(chosen: str | None, layer: str, sums: list[Sum], warnings: list[str]) -> Precision:
    """A layer's accumulator: `chosen` (warning if it can overflow) or the exact width of `sums`.

    `sums` lists every sum the accumulator holds (its products and bias); exact covers them all.
    """
    exact = [exact_accum(p, b) for p, b in sums]
    integer = max(i for _, i in exact)
    frac = max(w - i for w, i in exact)
    width = frac + integer
    exact_p = Precision.of(True, width, integer) if width <= MAX_ACCUM_WIDTH else None
    exact_text = str(exact_p) if exact_p else f"ap_fixed<{width},{integer}>"
    if chosen is not None:
        f = Precision.parse(chosen)
        if f.integer < integer or not f.signed:
            warnings.append(f"{layer}: accum {f} can overflow (the exact width is {exact_text})")
        return f
    if exact_p is None:
        capped = Precision.of(True, MAX_ACCUM_WIDTH, integer)
        warnings.append(
            f"{layer}: exact accum {exact_text} exceeds {MAX_ACCUM_WIDTH} bits; using {capped}, which rounds"
        )
        return capped
    return exact_p


# ----- the PID
def integrator_precision(state: Precision, limit: float) -> Precision:
    """The PID integrator: the state class's fraction bits, with the integer bits `limit` needs."""
    f = state
    need = max(f.integer, math.ceil(math.log2(limit + 1.0)) + 1)
    return Precision.of(True, f.frac + need, need, f.quant, f.overflow)


def difference_precision(input_: Precision) -> Precision:
    """The exact type of e - prev_e for two values of the input's precision."""
    fi = input_
    return Precision.of(True, fi.width + 1, fi.integer + 1)
