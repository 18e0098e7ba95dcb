"""Constant multiplication by canonical-signed-digit (CSD) form: what a weight costs where it is a
constant of its product (reuse factor 1, or any one-word weight bank).

A constant c times x is a sum of shifted copies of x, one per non-zero CSD digit of c (digits in
{-1, 0, 1}, no two adjacent non-zero: the fewest non-zero digits of any signed-digit form). HLS
folds such products: a zero weight costs nothing, one digit is a shift (wires), two digits one
adder in LUTs, and from CSD_DSP_DIGITS digits on the product goes to a DSP. The threshold is the one
that matches each of the ten published reuse-factor-1 matrices of tests/data/synthesis_reports.json
within 4 % (their weights quantised as the C++ literal becomes ap_fixed, AP_TRN; the review,
shared/review/estimator-2026-12-15.md section 5, found the same on twelve with rounded weights).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

#: Non-zero CSD digits from which HLS maps a constant product to a DSP (fewer: shifts and adds).
CSD_DSP_DIGITS = 3


def csd_digits(value: int) -> int:
    """Non-zero digits of the canonical-signed-digit form of an integer (that of |value|)."""
    v = abs(int(value))
    n = 0
    while v:
        if v & 1:
            n += 1
            v = v + 1 if v & 3 == 3 else v - 1  # ...11 -> a -1 digit and a carry; ...01 -> a +1 digit
        v >>= 1
    return n


@dataclass(frozen=True)
class ConstantProducts:
    """How the constant products of one weight matrix fold."""

    zeros: int  # weight 0: no product at all
    shifts: int  # one digit: a shift, no logic
    shift_adds: int  # two digits: one adder in LUTs
    dsp: int  # CSD_DSP_DIGITS or more: a DSP product
    terms_per_row: tuple[int, ...]  # non-zero products summed into each output

    @property
    def nonzero(self) -> int:
        return self.shifts + self.shift_adds + self.dsp


def classify(raw: Sequence[int], n_out: int, n_in: int) -> ConstantProducts:
    """The products of an n_out x n_in row-major matrix of raw weight words, by their CSD digits."""
    counts = [0, 0, 0, 0]
    rows = []
    for o in range(n_out):
        nz = 0
        for r in raw[o * n_in : (o + 1) * n_in]:
            d = csd_digits(r)
            counts[min(d, CSD_DSP_DIGITS)] += 1
            nz += d > 0
        rows.append(nz)
    return ConstantProducts(counts[0], counts[1], counts[2], counts[3], tuple(rows))


def dsp_weights(raw: Iterable[int]) -> int:
    """Weights with CSD_DSP_DIGITS or more non-zero digits (each a DSP product)."""
    return sum(csd_digits(r) >= CSD_DSP_DIGITS for r in raw)
