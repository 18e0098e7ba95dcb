// The one quantiser of spill-hls: an exact value (sign, magnitude, power of two) into a fixed
// format given at run time. The compile-time type (fixed.hpp) and the emulator both call it, so
// they are bit-exact with each other by construction.
//
// Semantics (Xilinx ap_fixed<W,I,Q,O,N>, documented behaviour; not vendor code):
//   value = raw * 2^-(W-I); quantise first (Q, on the exact value), then overflow (O, N).
// Quantisation of t = x / lsb:  AP_TRN floor; AP_TRN_ZERO toward zero; AP_RND ties to +inf;
//   AP_RND_ZERO ties to zero; AP_RND_MIN_INF ties to -inf; AP_RND_INF ties away from zero;
//   AP_RND_CONV ties to even; RND_CONV_ODD (ac_fixed's AC_RND_CONV_ODD) ties to odd. Non-tie
//   values go to the nearest in every AP_RND* mode. ac_fixed<W,I,S,Q,O> maps onto the same
//   modes (AC_TRN = TRN, ..., AC_WRAP = WRAP with N = 0; spill_hls.fixed names them).
// Overflow of the quantised integer k outside [kmin, kmax]:
//   AP_SAT clamp; AP_SAT_ZERO 0; AP_SAT_SYM clamp to [-kmax, kmax] (signed; for W = 1 the
//   lower bound is kmin); AP_WRAP keep the low W bits, with N > 0 the N top bits saturated
//   (signed: sign bit = sign of k, next N-1 bits = its complement; unsigned: N top bits = 1);
//   AP_WRAP_SM sign-magnitude wrap (signed only; see apply_overflow).
#pragma once

#include <cstdint>

namespace spill_hls::fx {

using u128 = unsigned __int128;
using i128 = __int128;

/// Quantisation modes, numbered as in the vendor's ap_q_mode, then ac_fixed's AC_RND_CONV_ODD.
enum QMode : int { RND = 0, RND_ZERO, RND_MIN_INF, RND_INF, RND_CONV, TRN, TRN_ZERO, RND_CONV_ODD };
/// Overflow modes, numbered as in the vendor's ap_o_mode.
enum OMode : int { SAT = 0, SAT_ZERO, SAT_SYM, WRAP, WRAP_SM };

constexpr int kMaxValueWidth = 64;  // widest type meant to hold a value
constexpr int kMaxWidth = 128;      // widest intermediate (e.g. a 64 x 64 product)

/// A fixed-point format known at run time.
struct Format {
    int W = 16, I = 6;
    bool S = true;
    QMode q = TRN;
    OMode o = WRAP;
    int N = 0;
    constexpr int F() const { return W - I; }
};

/// nullptr if the format is supported, else why not (one line).
constexpr const char* format_error(const Format& f) {
    if (f.W < 1 || f.W > kMaxWidth) return "width W must be between 1 and 128";
    if (f.q < RND || f.q > RND_CONV_ODD) return "unknown quantisation mode";
    if (f.o < SAT || f.o > WRAP_SM) return "unknown overflow mode";
    if (f.N < 0 || f.N > f.W) return "saturation bits N must be between 0 and W";
    if (!f.S && f.o == WRAP_SM) return "AP_WRAP_SM is not defined for unsigned types";
    if (f.I < -4096 || f.I > 4096) return "integer bits I must be between -4096 and 4096";
    return nullptr;
}

/// An exact value: (-1)^neg * mag * 2^exp.
struct Exact {
    bool neg = false;
    u128 mag = 0;
    int exp = 0;
};

/// The low w bits set (none for w <= 0, all for w >= 128).
constexpr u128 low_mask(int w) { return w <= 0 ? 0 : w >= 128 ? ~u128(0) : (u128(1) << w) - 1; }

/// The exact value of a double. NaN gives 0; +-infinity gives +-2^1024 (beyond every finite
/// double, so it saturates in AP_SAT* modes and wraps to the bits of 2^1024 in AP_WRAP).
inline Exact exact_from_double(double d) {
    uint64_t b;
    __builtin_memcpy(&b, &d, sizeof b);
    Exact x;
    x.neg = (b >> 63) != 0;
    const int e = int((b >> 52) & 0x7ff);
    const uint64_t m = b & ((uint64_t(1) << 52) - 1);
    if (e == 0x7ff) {
        if (m != 0) return Exact{};  // NaN
        x.mag = 1;
        x.exp = 1024;
    } else if (e == 0) {
        x.mag = m;  // zero or subnormal
        x.exp = -1074;
    } else {
        x.mag = m | (uint64_t(1) << 52);
        x.exp = e - 1075;
    }
    if (x.mag == 0) x.neg = false;
    return x;
}

/// The exact value of W raw bits with F fractional bits (signed: two's complement).
constexpr Exact exact_from_bits(u128 bits, int W, int F, bool S) {
    bits &= low_mask(W);
    Exact x;
    x.exp = -F;
    if (S && ((bits >> (W - 1)) & 1)) {
        x.neg = true;
        x.mag = (~bits + 1) & low_mask(W);  // -2^127 (W = 128) gives 2^127, as it should
    } else {
        x.mag = bits;
    }
    return x;
}

/// Does the quantiser round the magnitude up? qb: first dropped bit, r: any lower dropped bit.
constexpr bool round_up(QMode q, bool neg, bool qb, bool r, bool lsb) {
    const bool above = qb && r, any = qb || r;
    switch (q) {
        case TRN: return neg && any;                      // floor
        case TRN_ZERO: return false;                      // toward zero
        case RND: return neg ? above : qb;                // ties to +inf
        case RND_ZERO: return above;                      // ties to zero
        case RND_MIN_INF: return neg ? qb : above;        // ties to -inf
        case RND_INF: return qb;                          // ties away from zero
        case RND_CONV: return above || (qb && lsb);       // ties to even
        case RND_CONV_ODD: return above || (qb && !lsb);  // ties to odd
    }
    return false;
}

/// Apply the overflow mode to the low W bits w of the quantised integer k (over: k > kmax,
/// under: k < kmin); lD is bit W of k, neg the sign of k.
constexpr u128 apply_overflow(const Format& f, u128 w, bool over, bool under, bool neg, bool lD) {
    const int W = f.W;
    const u128 mask = low_mask(W);
    const u128 msb = u128(1) << (W - 1);
    if (!over && !under) return w;
    // bits [W-N, W-2] set to 1 (or cleared), the bits below the sign bit that N saturates
    const u128 sat_bits = f.N > 1 ? (low_mask(f.N - 1) << (W - f.N)) : 0;
    switch (f.o) {
        case SAT_ZERO: return 0;
        case WRAP:
            if (f.N == 0) return w;
            if (!f.S) return w | (low_mask(f.N) << (W - f.N));
            w = neg ? (w | msb) : (w & ~msb);
            return neg ? (w & ~sat_bits) : (w | sat_bits);
        case WRAP_SM: {
            // Sign-magnitude wrap: a value that wrapped onto the wrong sign is reflected
            // (bitwise complement) so that the magnitude keeps counting from the rail.
            const bool ro = (w >> (W - 1)) & 1;
            if (f.N == 0) {
                if (lD != ro) w = (~w & mask & ~msb) | (lD ? msb : 0);
                return w;
            }
            if (f.N == 1) {
                if (neg != ro) w = ~w & mask;
            } else {
                const bool lno = (w >> (W - f.N)) & 1;
                if (lno == neg) w = ~w & mask;
                w = neg ? (w & ~sat_bits) : (w | sat_bits);
            }
            return neg ? (w | msb) : (w & ~msb);
        }
        case SAT:
        case SAT_SYM:
        default:
            if (!f.S) return over ? mask : 0;
            if (over) return msb - 1;
            return f.o == SAT_SYM ? (msb | 1) : msb;
    }
}

/// Quantise an exact value into format f; returns the W raw bits (zero-extended).
constexpr u128 quantise(const Format& f, const Exact& x) {
    if (x.mag == 0) return 0;
    const int W = f.W;
    const int d = -f.F() - x.exp;  // > 0: bits below the LSB to drop; < 0: left shift
    u128 lo = 0, hi = 0;           // the quantised magnitude, 256 bits (mod 2^256)
    bool huge = false;             // quantised magnitude >= 2^128
    if (d > 0) {
        const u128 fl = d >= 128 ? 0 : x.mag >> d;
        const bool qb = d - 1 >= 128 ? false : ((x.mag >> (d - 1)) & 1) != 0;
        const bool r = d - 1 >= 128 ? true : (x.mag & low_mask(d - 1)) != 0;
        lo = fl + (round_up(f.q, x.neg, qb, r, (fl & 1) != 0) ? 1 : 0);
    } else {
        const int sh = -d;
        lo = sh >= 128 ? 0 : x.mag << sh;
        hi = sh == 0 ? 0 : sh >= 256 ? 0 : sh >= 128 ? x.mag << (sh - 128) : x.mag >> (128 - sh);
        huge = sh >= 128 ? true : hi != 0;
    }
    const bool neg = x.neg && (huge || lo != 0);
    const u128 kmax = f.S ? (u128(1) << (W - 1)) - 1 : low_mask(W);
    const u128 negmax = f.S ? u128(1) << (W - 1) : 0;  // |kmin|
    const bool over = !neg && (huge || lo > kmax);
    bool under = neg && (huge || lo > negmax);
    if (f.o == SAT_SYM && f.S && neg && lo == negmax) under = true;  // -2^(W-1) -> -kmax
    if (neg) {  // two's complement of the 256-bit magnitude
        hi = ~hi + (lo == 0 ? 1 : 0);
        lo = ~lo + 1;
    }
    const u128 w = lo & low_mask(W);
    const bool lD = W < 128 ? ((lo >> W) & 1) != 0 : (hi & 1) != 0;
    return apply_overflow(f, w, over, under, neg, lD);
}

/// Quantise a double (exact decoding of its value; NaN and infinity as in exact_from_double).
inline u128 quantise_double(const Format& f, double d) { return quantise(f, exact_from_double(d)); }

/// The value of W raw bits with F fractional bits, rounded to the nearest double (ties to even;
/// exact whenever the value fits the double's 53 bits and normal exponent range).
inline double bits_to_double(u128 bits, int W, int F, bool S) {
    const Exact x = exact_from_bits(bits, W, F, S);
    if (x.mag == 0) return 0.0;
    double m;
    if (x.mag >> 64) {
        // Round the 128-bit magnitude to 64 significant bits keeping a sticky bit, so that the
        // conversion below rounds once (to nearest even) like an exact conversion.
        int lz = 0;
        for (u128 t = x.mag; !(t >> 127); t <<= 1) ++lz;
        const int drop = 64 - lz;
        const uint64_t top = uint64_t(x.mag >> drop) | ((x.mag & low_mask(drop)) != 0 ? 1 : 0);
        m = __builtin_ldexp(double(top), drop);
    } else {
        m = double(uint64_t(x.mag));
    }
    double v;
    if (x.exp >= -1022 && x.exp <= 1023) {
        // times an exact power of two built from its bits: one IEEE rounding, as ldexp, but
        // much cheaper
        const uint64_t p = uint64_t(x.exp + 1023) << 52;
        double scale;
        __builtin_memcpy(&scale, &p, sizeof scale);
        v = m * scale;
    } else {
        v = __builtin_ldexp(m, x.exp);
    }
    return x.neg ? -v : v;
}

/// Sign-extend W raw bits to 128 (signed formats) or keep them zero-extended (unsigned).
constexpr i128 extend(u128 bits, int W, bool S) {
    bits &= low_mask(W);
    if (S && W < 128 && ((bits >> (W - 1)) & 1)) bits |= ~low_mask(W);
    return i128(bits);
}

}  // namespace spill_hls::fx
