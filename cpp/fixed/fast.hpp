// Fast path of the run-time quantiser for the common formats (W <= 53, |F| <= 1022): the scaled
// double y2 = x * 2^(F+1) is exact, so floor(|y2|) holds the kept magnitude and the first dropped
// bit, and y2 != floor(y2) says whether any lower bit is set: the same round-up decision as
// quantise() takes; the overflow step is quantise()'s own apply_overflow on an int64. Values it
// cannot take exactly (NaN, infinity, |y2| >= 2^63, and for F < 0 a y2 that underflowed to zero)
// fall back to quantise_double().
// Bit-identical with quantise_double() by construction (tests/test_fixed_fast.py checks it).
#pragma once

#include <cstdint>
#include <type_traits>

#include "fixed/quantise.hpp"

namespace spill_hls::fx {

constexpr int kFastMaxWidth = 53;

/// Can the fast path take format f? (otherwise every value goes through quantise_double)
constexpr bool fast_format(const Format& f) {
    return format_error(f) == nullptr && f.W <= kFastMaxWidth && f.F() >= -1022 &&
           f.F() <= 1022;
}

/// Per-format constants of the fast path.
struct FastFormat {
    Format f;
    double scale2 = 1, inv_scale = 1;  // 2^(F+1), 2^-F (both normal doubles)
    int64_t kmax = 0, kmin = 0;        // kmin: quantised integers below it are "under"

    explicit FastFormat(const Format& g) : f(g) {
        const uint64_t ps = uint64_t(f.F() + 1024) << 52, pi = uint64_t(1023 - f.F()) << 52;
        __builtin_memcpy(&scale2, &ps, sizeof scale2);
        __builtin_memcpy(&inv_scale, &pi, sizeof inv_scale);
        kmax = f.S ? (int64_t(1) << (f.W - 1)) - 1 : (int64_t(1) << f.W) - 1;
        kmin = f.S ? -(int64_t(1) << (f.W - 1)) : 0;
        if (f.S && f.o == SAT_SYM) kmin += 1;  // -2^(W-1) -> -kmax (W = 1: -1, the rail)
    }
};

/// round_up() without branches (same truth table: checked exhaustively below).
template <QMode Q>
constexpr unsigned round_up_bits(unsigned neg, unsigned qb, unsigned r, unsigned lsb) {
    switch (Q) {
        case TRN: return neg & (qb | r);
        case TRN_ZERO: return 0;
        case RND: return qb & ((neg ^ 1) | r);
        case RND_ZERO: return qb & r;
        case RND_MIN_INF: return qb & (neg | r);
        case RND_INF: return qb;
        case RND_CONV: return qb & (r | lsb);
    }
    return 0;
}

template <QMode Q>
constexpr bool round_up_bits_agree() {
    for (unsigned c = 0; c < 16; ++c) {
        const unsigned n = c & 1, qb = (c >> 1) & 1, r = (c >> 2) & 1, l = (c >> 3) & 1;
        if (round_up_bits<Q>(n, qb, r, l) != unsigned(round_up(Q, n, qb, r, l))) return false;
    }
    return true;
}
static_assert(round_up_bits_agree<RND>() && round_up_bits_agree<RND_ZERO>() &&
              round_up_bits_agree<RND_MIN_INF>() && round_up_bits_agree<RND_INF>() &&
              round_up_bits_agree<RND_CONV>() && round_up_bits_agree<TRN>() &&
              round_up_bits_agree<TRN_ZERO>());

/// The raw integer (sign-extended) of x in format ff.f, or false if x needs the general path.
/// Q is ff.f.q; NegF is ff.f.F() < 0 (then the scaling can underflow).
template <QMode Q, bool NegF>
inline bool fast_raw(const FastFormat& ff, double x, int64_t& out) {
    constexpr uint64_t kLimit = uint64_t(1023 + 63) << 52;  // bits of 2^63
    const double y2 = x * ff.scale2;  // 2 x 2^F: exact unless it left [2^-1074, 2^63)
    uint64_t b;
    __builtin_memcpy(&b, &y2, sizeof b);
    const uint64_t neg = b >> 63;
    const uint64_t ab = b & ~(uint64_t(1) << 63);
    // NaN, infinity and |y2| >= 2^63 fail; with F < 0 so does a zero y2 (x = 0, or an underflow
    // that lost the "any dropped bit"); a nonzero subnormal y2 is inexact but has the right sign
    // and is below 1, which is all the rounding decision looks at.
    if (__builtin_expect(NegF ? (ab - 1 >= kLimit - 1) : (ab >= kLimit), 0)) return false;
    double a2;
    __builtin_memcpy(&a2, &ab, sizeof a2);
    const int64_t h = int64_t(a2);  // floor(2 |y|): the kept magnitude and the first dropped bit
    const unsigned qb = unsigned(h & 1), r = double(h) != a2;  // r: any lower dropped bit
    const int64_t t = h >> 1;
    const int64_t mag = t + int64_t(round_up_bits<Q>(unsigned(neg), qb, r, unsigned(t & 1)));
    const int64_t k = (mag ^ -int64_t(neg)) + int64_t(neg);  // neg ? -mag : mag
    if (__builtin_expect(uint64_t(k - ff.kmin) <= uint64_t(ff.kmax - ff.kmin), 1)) {
        out = k;
        return true;
    }
    const int W = ff.f.W;
    const u128 w = u128(uint64_t(k)) & low_mask(W);
    const bool lD = ((uint64_t(k) >> W) & 1) != 0;
    out = int64_t(extend(apply_overflow(ff.f, w, k > ff.kmax, k < ff.kmin, k < 0, lD), W, ff.f.S));
    return true;
}

/// The general path's raw integer for x (sign-extended to 64 bits; W <= 64); out of line, so
/// that the fast loops stay small.
[[gnu::noinline, gnu::cold]] inline int64_t general_raw(const Format& f, double x) {
    return int64_t(extend(quantise_double(f, x), f.W, f.S));
}

/// Quantise n doubles to raw integers (fast formats only; see fast_format).
template <QMode Q, bool NegF>
void fast_raw_loop(const FastFormat& fmt, const double* in, int64_t* out, long n) {
    const FastFormat ff = fmt;  // a local copy: stores to out cannot alias it
    for (long i = 0; i < n; ++i) {
        int64_t k;
        if (!fast_raw<Q, NegF>(ff, in[i], k)) k = general_raw(ff.f, in[i]);
        out[i] = k;
    }
}

/// Quantise n doubles to the represented values (fast formats only): raw * 2^-F, exact.
template <QMode Q, bool NegF>
void fast_value_loop(const FastFormat& fmt, const double* in, double* out, long n) {
    const FastFormat ff = fmt;
    for (long i = 0; i < n; ++i) {
        int64_t k;
        if (!fast_raw<Q, NegF>(ff, in[i], k)) k = general_raw(ff.f, in[i]);
        out[i] = double(k) * ff.inv_scale;
    }
}

/// One loop for quantisation mode Q: raw integers (Out = int64_t) or values (Out = double).
template <QMode Q, class Out>
void fast_loop(const FastFormat& ff, const double* in, Out* out, long n) {
    const bool negf = ff.f.F() < 0;
    if constexpr (std::is_same_v<Out, double>) {
        negf ? fast_value_loop<Q, true>(ff, in, out, n) : fast_value_loop<Q, false>(ff, in, out, n);
    } else {
        static_assert(std::is_same_v<Out, int64_t>);
        negf ? fast_raw_loop<Q, true>(ff, in, out, n) : fast_raw_loop<Q, false>(ff, in, out, n);
    }
}

/// Quantise n doubles of a fast format (fast_format(f)), dispatching on the format once.
template <class Out>
void fast_quantise(const Format& f, const double* in, Out* out, long n) {
    const FastFormat ff(f);
    switch (f.q) {
        case RND: return fast_loop<RND>(ff, in, out, n);
        case RND_ZERO: return fast_loop<RND_ZERO>(ff, in, out, n);
        case RND_MIN_INF: return fast_loop<RND_MIN_INF>(ff, in, out, n);
        case RND_INF: return fast_loop<RND_INF>(ff, in, out, n);
        case RND_CONV: return fast_loop<RND_CONV>(ff, in, out, n);
        case TRN: return fast_loop<TRN>(ff, in, out, n);
        case TRN_ZERO: return fast_loop<TRN_ZERO>(ff, in, out, n);
    }
}

}  // namespace spill_hls::fx
