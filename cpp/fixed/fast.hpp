// Fast path of the run-time quantiser for the common formats (W <= 53, |F| <= 1022), used by the
// numpy API; selected once per call (fast_quantise dispatches on Q, the sign of F and O).
// - Vector loop (SSE2, two values at a time, double arithmetic only): y = x 2^F is exact; for
//   |y| < 2^51 rint, floor and the fraction of |y| are exact too, and give the round-up decision;
//   AP_SAT / AP_SAT_SYM / AP_SAT_ZERO rails are applied in-vector (values from apply_overflow).
// - Scalar path (fast_raw) for a pair with a lane the vector loop cannot finish (wrap-mode
//   overflow, |y| >= 2^51, NaN, inf, an underflowed y): y2 = x 2^(F+1) exact, floor(|y2|) holds
//   the kept magnitude and the first dropped bit, y2 != floor(y2) any lower bit; the overflow step
//   is quantise()'s own apply_overflow on an int64.
// - What that cannot take exactly (NaN, infinity, |y2| >= 2^63, an underflowed y2) goes to
//   quantise_double(), the general path.
// Bit-identical with quantise_double() (tests/test_fixed_fast.py runs both on every Q x O).
#pragma once

#include <cstdint>
#include <type_traits>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "fixed/quantise.hpp"

namespace spill_hls::fx {

constexpr int kFastMaxWidth = 53;

/// Can the fast path take format f? (otherwise every value goes through quantise_double)
constexpr bool fast_format(const Format& f) {
    // ties to odd (ac_fixed's AC_RND_CONV_ODD) takes the general path: it has no vector loop
    return format_error(f) == nullptr && f.W <= kFastMaxWidth && f.F() >= -1022 && f.F() <= 1022 &&
           f.q != RND_CONV_ODD;
}

/// How the vector loop treats an out-of-range quantised integer: clamp to the rails (AP_SAT,
/// AP_SAT_SYM), zero (AP_SAT_ZERO), or leave it to the scalar path (the wrap modes).
enum OverflowClass : int { kClamp = 0, kZero, kScalar };

/// Per-format constants of the fast path.
struct FastFormat {
    Format f;
    double scale = 1, scale2 = 1, inv_scale = 1;  // 2^F, 2^(F+1), 2^-F (all normal doubles)
    int64_t kmax = 0, kmin = 0;                   // kmin: quantised integers below it are "under"
    double kmax_d = 0, kmin_d = 0;                // the same as doubles (exact: W <= 53)
    double rail_hi = 0, rail_lo = 0;              // AP_SAT / AP_SAT_SYM results above kmax and below kmin
    int oc = kScalar;

    explicit FastFormat(const Format& g) : f(g) {
        const uint64_t ps = uint64_t(f.F() + 1024) << 52, pi = uint64_t(1023 - f.F()) << 52;
        __builtin_memcpy(&scale2, &ps, sizeof scale2);
        scale = scale2 * 0.5;
        __builtin_memcpy(&inv_scale, &pi, sizeof inv_scale);
        kmax = f.S ? (int64_t(1) << (f.W - 1)) - 1 : (int64_t(1) << f.W) - 1;
        kmin = f.S ? -(int64_t(1) << (f.W - 1)) : 0;
        if (f.S && f.o == SAT_SYM) kmin += 1;  // -2^(W-1) -> -kmax (W = 1: -1, the rail)
        kmax_d = double(kmax);
        kmin_d = double(kmin);
        oc = f.o == SAT || f.o == SAT_SYM ? kClamp : f.o == SAT_ZERO ? kZero : kScalar;
        // the rails as apply_overflow gives them (W = 1 AP_SAT_SYM: -1, not -kmax = 0)
        rail_hi = double(int64_t(extend(apply_overflow(f, 0, true, false, false, false), f.W, f.S)));
        rail_lo = double(int64_t(extend(apply_overflow(f, 0, false, true, true, false), f.W, f.S)));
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
        case RND_CONV_ODD: return qb & (r | (lsb ^ 1));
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
              round_up_bits_agree<TRN_ZERO>() && round_up_bits_agree<RND_CONV_ODD>());

/// The raw integer (sign-extended) of x in format ff.f, or false if x needs the general path.
/// Q is ff.f.q; NegF is ff.f.F() < 0 (then the scaling can underflow).
template <QMode Q, bool NegF>
inline bool fast_raw(const FastFormat& ff, double x, int64_t& out) {
    constexpr uint64_t kLimit = uint64_t(1023 + 63) << 52;  // bits of 2^63
    const double y2 = x * ff.scale2;                        // 2 x 2^F: exact unless it left [2^-1074, 2^63)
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

/// Quantise n doubles, one at a time (fast_raw, else the general path): raw integers.
template <QMode Q, bool NegF>
void scalar_raw_loop(const FastFormat& ff, const double* in, int64_t* out, long n) {
    for (long i = 0; i < n; ++i) {
        int64_t k;
        if (!fast_raw<Q, NegF>(ff, in[i], k)) k = general_raw(ff.f, in[i]);
        out[i] = k;
    }
}

/// As scalar_raw_loop, the represented values: raw * 2^-F (exact).
template <QMode Q, bool NegF>
void scalar_value_loop(const FastFormat& ff, const double* in, double* out, long n) {
    for (long i = 0; i < n; ++i) {
        int64_t k;
        if (!fast_raw<Q, NegF>(ff, in[i], k)) k = general_raw(ff.f, in[i]);
        out[i] = double(k) * ff.inv_scale;
    }
}

// Two values at a time, all in double arithmetic (SSE2): the same decisions as fast_raw for
// |y| < 2^51 and an in-range result, with y = x 2^F exact. n = (|y| + 2^52) - 2^52 is rint(|y|),
// floor = n - (n > |y|), frac = |y| - floor exactly; AP_RND_CONV's magnitude is n itself. A lane
// outside those conditions clears its ok mask and the caller redoes the block with the scalar
// loop. Other targets use the scalar loop for everything.
#if defined(__SSE2__)
template <QMode Q, bool NegF, int OC>
[[gnu::always_inline]] inline __m128d vec_k(const FastFormat& ff, const double* in, __m128d& k) {
    const __m128d sgn = _mm_set1_pd(-0.0), one = _mm_set1_pd(1.0), half = _mm_set1_pd(0.5);
    const __m128d x = _mm_loadu_pd(in);
    const __m128d y = _mm_mul_pd(x, _mm_set1_pd(ff.scale));
    const __m128d sign = _mm_and_pd(y, sgn);
    const __m128d neg = _mm_cmplt_pd(y, _mm_setzero_pd());  // -0 rounds to 0 in every mode
    const __m128d a = _mm_andnot_pd(sgn, y);
    __m128d ok = _mm_cmplt_pd(a, _mm_set1_pd(0x1p51));  // false for NaN and infinity
    if constexpr (NegF)                                 // a zero y from a nonzero x underflowed
        ok = _mm_and_pd(ok, _mm_or_pd(_mm_cmpneq_pd(a, _mm_setzero_pd()), _mm_cmpeq_pd(x, _mm_setzero_pd())));
    const __m128d big = _mm_set1_pd(0x1p52);
    const __m128d n = _mm_sub_pd(_mm_add_pd(a, big), big);
    const __m128d fl = _mm_sub_pd(n, _mm_and_pd(_mm_cmpgt_pd(n, a), one));
    const __m128d frac = _mm_sub_pd(a, fl);
    __m128d mag;
    if constexpr (Q == RND_CONV) {
        mag = n;
    } else if constexpr (Q == TRN_ZERO) {
        mag = fl;
    } else {
        __m128d up;
        const __m128d gt = _mm_cmpgt_pd(frac, half), eq = _mm_cmpeq_pd(frac, half);
        if constexpr (Q == TRN) up = _mm_and_pd(neg, _mm_cmpneq_pd(frac, _mm_setzero_pd()));
        if constexpr (Q == RND) up = _mm_or_pd(gt, _mm_andnot_pd(neg, eq));
        if constexpr (Q == RND_ZERO) up = gt;
        if constexpr (Q == RND_MIN_INF) up = _mm_or_pd(gt, _mm_and_pd(neg, eq));
        if constexpr (Q == RND_INF) up = _mm_cmpge_pd(frac, half);
        mag = _mm_add_pd(fl, _mm_and_pd(up, one));
    }
    k = _mm_xor_pd(mag, sign);  // -0 for a negative zero magnitude
    const __m128d over = _mm_cmpgt_pd(k, _mm_set1_pd(ff.kmax_d));
    const __m128d under = _mm_cmplt_pd(k, _mm_set1_pd(ff.kmin_d));
    if constexpr (OC == kClamp) {  // apply_overflow's rails for AP_SAT / AP_SAT_SYM
        k = _mm_or_pd(_mm_andnot_pd(over, k), _mm_and_pd(over, _mm_set1_pd(ff.rail_hi)));
        k = _mm_or_pd(_mm_andnot_pd(under, k), _mm_and_pd(under, _mm_set1_pd(ff.rail_lo)));
    } else if constexpr (OC == kZero) {  // AP_SAT_ZERO
        k = _mm_andnot_pd(_mm_or_pd(over, under), k);
    } else {  // the wrap modes: out-of-range lanes go scalar
        ok = _mm_andnot_pd(_mm_or_pd(over, under), ok);
    }
    return ok;
}

/// Quantise n doubles of a fast format to raw integers (sign-extended int64).
template <QMode Q, bool NegF, int OC>
void fast_raw_loop(const FastFormat& fmt, const double* in, int64_t* out, long n) {
    const FastFormat ff = fmt;  // a local copy: stores to out cannot alias it
    const __m128d magic = _mm_set1_pd(0x1.8p52);
    long i = 0;
    for (; i + 2 <= n; i += 2) {
        __m128d k;
        const __m128d ok = vec_k<Q, NegF, OC>(ff, in + i, k);
        // |k| < 2^51: its integer is the low mantissa bits of k + 1.5 2^52, less those of 1.5 2^52
        const __m128i r = _mm_sub_epi64(_mm_castpd_si128(_mm_add_pd(k, magic)), _mm_castpd_si128(magic));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), r);
        if (__builtin_expect(_mm_movemask_pd(ok) != 3, 0)) scalar_raw_loop<Q, NegF>(ff, in + i, out + i, 2);
    }
    scalar_raw_loop<Q, NegF>(ff, in + i, out + i, n - i);
}

/// Quantise n doubles of a fast format to the represented values: raw * 2^-F, exact.
template <QMode Q, bool NegF, int OC>
void fast_value_loop(const FastFormat& fmt, const double* in, double* out, long n) {
    const FastFormat ff = fmt;
    const __m128d inv = _mm_set1_pd(ff.inv_scale);
    long i = 0;
    for (; i + 2 <= n; i += 2) {
        __m128d k;
        const __m128d ok = vec_k<Q, NegF, OC>(ff, in + i, k);
        // -0 + 0 = +0, as the general path gives
        _mm_storeu_pd(out + i, _mm_mul_pd(_mm_add_pd(k, _mm_setzero_pd()), inv));
        if (__builtin_expect(_mm_movemask_pd(ok) != 3, 0)) scalar_value_loop<Q, NegF>(ff, in + i, out + i, 2);
    }
    scalar_value_loop<Q, NegF>(ff, in + i, out + i, n - i);
}
#else
template <QMode Q, bool NegF, int OC>
void fast_raw_loop(const FastFormat& ff, const double* in, int64_t* out, long n) {
    scalar_raw_loop<Q, NegF>(ff, in, out, n);
}
template <QMode Q, bool NegF, int OC>
void fast_value_loop(const FastFormat& ff, const double* in, double* out, long n) {
    scalar_value_loop<Q, NegF>(ff, in, out, n);
}
#endif

/// One loop for quantisation mode Q: raw integers (Out = int64_t) or values (Out = double).
template <QMode Q, bool NegF, int OC, class Out>
void fast_loop3(const FastFormat& ff, const double* in, Out* out, long n) {
    if constexpr (std::is_same_v<Out, double>) {
        fast_value_loop<Q, NegF, OC>(ff, in, out, n);
    } else {
        static_assert(std::is_same_v<Out, int64_t>);
        fast_raw_loop<Q, NegF, OC>(ff, in, out, n);
    }
}

template <QMode Q, class Out>
void fast_loop(const FastFormat& ff, const double* in, Out* out, long n) {
    const bool negf = ff.f.F() < 0;
    switch (ff.oc) {
        case kClamp:
            return negf ? fast_loop3<Q, true, kClamp>(ff, in, out, n)
                        : fast_loop3<Q, false, kClamp>(ff, in, out, n);
        case kZero:
            return negf ? fast_loop3<Q, true, kZero>(ff, in, out, n)
                        : fast_loop3<Q, false, kZero>(ff, in, out, n);
        default:
            return negf ? fast_loop3<Q, true, kScalar>(ff, in, out, n)
                        : fast_loop3<Q, false, kScalar>(ff, in, out, n);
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
        case RND_CONV_ODD: break;  // never a fast format (fast_format)
    }
}

}  // namespace spill_hls::fx
