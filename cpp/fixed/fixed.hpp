// The compile-time fixed-point type of spill-hls: Num<W, I, S, Q, O, N, IsInt>, with the
// semantics of Xilinx ap_fixed / ap_ufixed (IsInt = false) and ap_int / ap_uint (IsInt = true:
// W = I, conversions truncate toward zero and wrap, like C integers). Every conversion goes
// through the run-time quantiser (quantise.hpp), so the two are bit-exact by construction.
//
// Result types at full precision, as in ap_fixed (F = W - I):
//   a * b   <W1 + W2, I1 + I2>, signed if either is
//   a +- b  I = max(I1 + (S2 & !S1), I2 + (S1 & !S2)) + 1, F = max(F1, F2); a - b is signed
//   -a      <W + 1, I + 1>, signed
//   & | ^   I = max(I1 + (S2 & !S1), I2 + (S1 & !S2)), F = max(F1, F2)
// Operations of two integer types give integer types. With a C integer the integer is taken as
// an ap_int of its width; with a float or double the fixed value is converted to double.
// Shifts keep the type and shift the raw bits (wrapping), as the vendor's do.
#pragma once

#include <climits>
#include <iosfwd>
#include <type_traits>

#include "quantise.hpp"

namespace spill_hls::fx {

template <int W, int I, bool S, QMode Q = TRN, OMode O = WRAP, int N = 0, bool IsInt = false>
class Num;

template <int W, int I, bool S, QMode Q = TRN, OMode O = WRAP, int N = 0>
using Fixed = Num<W, I, S, Q, O, N, false>;
template <int W, bool S>
using Int = Num<W, W, S, TRN_ZERO, WRAP, 0, true>;

template <class T>
struct is_num : std::false_type {};
template <int W, int I, bool S, QMode Q, OMode O, int N, bool B>
struct is_num<Num<W, I, S, Q, O, N, B>> : std::true_type {};
template <class T>
constexpr bool is_num_v = is_num<std::remove_cv_t<std::remove_reference_t<T>>>::value;
template <class T>
constexpr bool is_cint_v = std::is_integral_v<T> || std::is_same_v<T, i128> || std::is_same_v<T, u128>;
template <class T>
constexpr bool cint_signed_v = std::is_same_v<T, i128> || (std::is_integral_v<T> && std::is_signed_v<T>);
template <class T>
constexpr bool is_cfloat_v = std::is_floating_point_v<T>;

/// A C integer as the ap_int of its width.
template <class T>
using int_of = Int<int(sizeof(T) * 8), cint_signed_v<T>>;

constexpr int cmax(int a, int b) { return a > b ? a : b; }

/// Make a Num from raw bits (only the low W bits are read).
template <class T>
constexpr T from_bits(u128 bits) {
    T r;
    r.set_bits(bits);
    return r;
}

/// One bit of a Num, readable and writable (x[i]).
template <class T>
class BitRef {
  public:
    constexpr BitRef(T* t, int i) : t_(t), i_(i) {}
    // An index outside the 128 stored bits reads 0 and writes nothing (the vendor asserts).
    constexpr operator bool() const { return i_ >= 0 && i_ < 128 && ((t_->bits() >> i_) & 1); }
    constexpr BitRef& operator=(bool b) {
        if (i_ < 0 || i_ >= 128) return *this;
        const u128 m = u128(1) << i_;
        t_->set_bits(b ? (t_->bits() | m) : (t_->bits() & ~m));
        return *this;
    }
    constexpr BitRef& operator=(const BitRef& o) { return *this = bool(o); }
    constexpr bool operator~() const { return !bool(*this); }
    constexpr bool to_bool() const { return bool(*this); }

  private:
    T* t_;
    int i_;
};

/// Bits hi..lo of a Num as an unsigned integer (x.range(hi, lo)); hi < lo reverses in the
/// vendor's; here that range is empty (reads 0, writes nothing), as is one outside bits 0..127.
template <class T>
class RangeRef {
  public:
    constexpr RangeRef(T* t, int hi, int lo) : t_(t), hi_(hi), lo_(lo) {}
    constexpr bool empty() const { return hi_ < lo_ || lo_ < 0 || lo_ >= 128; }
    constexpr u128 value() const { return empty() ? 0 : (t_->bits() >> lo_) & low_mask(hi_ - lo_ + 1); }
    constexpr operator unsigned long long() const { return (unsigned long long)value(); }
    constexpr unsigned long long to_uint64() const { return (unsigned long long)value(); }
    constexpr long long to_int64() const { return (long long)value(); }
    constexpr unsigned to_uint() const { return (unsigned)value(); }
    constexpr int to_int() const { return (int)value(); }
    constexpr int length() const { return hi_ - lo_ + 1; }
    template <class V, std::enable_if_t<is_cint_v<V> || is_num_v<V>, int> = 0>
    constexpr RangeRef& operator=(const V& v) {
        u128 x;
        if constexpr (is_num_v<V>) x = v.bits();
        else x = u128(v);
        if (empty()) return *this;
        const u128 m = low_mask(hi_ - lo_ + 1) << lo_;
        t_->set_bits((t_->bits() & ~m) | ((x << lo_) & m));
        return *this;
    }
    constexpr RangeRef& operator=(const RangeRef& o) { return *this = (unsigned long long)o; }

  private:
    T* t_;
    int hi_, lo_;
};

template <class A, class B>
struct Res;
namespace detail {
template <class Acc, class T>
constexpr auto addend(const T& o);
}  // namespace detail

template <int W, int I, bool S, QMode Q, OMode O, int N, bool IsInt>
class Num {
    static_assert(W >= 1, "spill_hls::fx: a fixed-point width must be at least 1");
    static_assert(W <= kMaxWidth,
                  "spill_hls::fx: widths above 128 bits are not supported (values up to 64 bits, "
                  "intermediates such as products up to 128)");
    static_assert(N >= 0 && N <= W, "spill_hls::fx: saturation bits N must be in 0..W");
    static_assert(S || O != WRAP_SM, "spill_hls::fx: AP_WRAP_SM is not defined for unsigned types");
    static_assert(!IsInt || (W == I && Q == TRN_ZERO && O == WRAP && N == 0),
                  "spill_hls::fx: integer types are Int<W, S>");

  public:
    static constexpr int width = W, iwidth = I, fwidth = W - I;
    static constexpr int i_width = I;  // ac_types' name
    static constexpr bool is_signed = S, is_int = IsInt;
    static constexpr bool sign = S;  // ac_types' name
    static constexpr Format format{W, I, S, Q, O, N};
    /// The raw integer, sign- or zero-extended from W bits (public, as hls4ml-style code uses .V).
    using raw_t = std::conditional_t<(W <= 64), std::conditional_t<S, long long, unsigned long long>,
                                     std::conditional_t<S, i128, u128>>;
    raw_t V = 0;

    constexpr Num() = default;
    template <int W2, int I2, bool S2, QMode Q2, OMode O2, int N2, bool B2>
    constexpr Num(const Num<W2, I2, S2, Q2, O2, N2, B2>& o) {
        set_bits(quantise(format, exact_from_bits(o.bits(), W2, W2 - I2, S2)));
    }
    template <class T, std::enable_if_t<is_cint_v<T>, int> = 0>
    constexpr Num(T v) {
        Exact x;
        if constexpr (cint_signed_v<T>) {
            x.neg = v < 0;
            x.mag = x.neg ? u128(0) - u128(i128(v)) : u128(v);
        } else {
            x.mag = u128(v);
        }
        set_bits(quantise(format, x));
    }
    Num(double d) { set_bits(quantise_double(format, d)); }
    Num(float d) { set_bits(quantise_double(format, double(d))); }
    template <class T>
    Num(const RangeRef<T>& r) : Num(Int<kMaxWidth, false>::from_raw(r.value())) {}
    template <class T>
    Num(const BitRef<T>& b) : Num(int(bool(b))) {}

    /// The W raw bits, zero-extended.
    constexpr u128 bits() const { return u128(V) & low_mask(W); }
    constexpr void set_bits(u128 b) { V = raw_t(extend(b, W, S)); }
    static constexpr Num from_raw(u128 b) { return from_bits<Num>(b); }

    // conversions
    double to_double() const { return bits_to_double(bits(), W, W - I, S); }
    float to_float() const { return float(to_double()); }
    /// Integer part, truncated toward zero (as the vendor's to_int), as a 128-bit integer.
    constexpr i128 to_i128() const {
        return extend(
            quantise(Format{128, 128, true, TRN_ZERO, WRAP, 0}, exact_from_bits(bits(), W, W - I, S)), 128,
            true);
    }
    constexpr int to_int() const { return int(to_i128()); }
    constexpr unsigned to_uint() const { return unsigned(to_i128()); }
    constexpr long long to_int64() const { return (long long)(to_i128()); }
    constexpr unsigned long long to_uint64() const { return (unsigned long long)(to_i128()); }
    constexpr long to_long() const { return long(to_i128()); }
    constexpr unsigned long to_ulong() const { return (unsigned long)(to_i128()); }
    constexpr bool to_bool() const { return bits() != 0; }
    constexpr bool is_neg() const { return S && ((bits() >> (W - 1)) & 1); }
    constexpr int length() const { return W; }
    /// Fixed types convert implicitly to double, integer types to long long / unsigned long long.
    using implicit_t =
        std::conditional_t<IsInt, std::conditional_t<S, long long, unsigned long long>, double>;
    operator implicit_t() const {
        if constexpr (IsInt) return implicit_t(to_i128());
        else return to_double();
    }

    // bit and range access (the raw bits, LSB = bit 0)
    constexpr BitRef<Num> operator[](int i) { return BitRef<Num>(this, i); }
    constexpr bool operator[](int i) const { return (bits() >> i) & 1; }
    constexpr BitRef<Num> bit(int i) { return BitRef<Num>(this, i); }
    constexpr bool get_bit(int i) const { return (bits() >> i) & 1; }
    constexpr RangeRef<Num> range(int hi, int lo) { return RangeRef<Num>(this, hi, lo); }
    constexpr RangeRef<Num> range() { return RangeRef<Num>(this, W - 1, 0); }
    constexpr Int<W, false> range(int hi, int lo) const {
        return Int<W, false>::from_raw((bits() >> lo) & low_mask(hi - lo + 1));
    }
    constexpr Int<W, false> range() const { return Int<W, false>::from_raw(bits()); }
    constexpr RangeRef<Num> operator()(int hi, int lo) { return range(hi, lo); }
    /// ac_types' slice: WS raw bits from bit lsb, as an integer of WS bits and this type's sign.
    template <int WS>
    constexpr Num<WS, WS, S, TRN, WRAP, 0, false> slc(int lsb) const {
        return Num<WS, WS, S, TRN, WRAP, 0, false>::from_raw((bits() >> lsb) & low_mask(WS));
    }
    /// ac_types' slice assignment: the raw bits of x into bits lsb.. of this value.
    template <class X>
    constexpr Num& set_slc(int lsb, const X& x) {
        const u128 m = low_mask(X::width) << lsb;
        set_bits((bits() & ~m) | ((x.bits() << lsb) & m));
        return *this;
    }

    // unary
    constexpr Num<W + 1, I + 1, true, IsInt ? TRN_ZERO : TRN, WRAP, 0, IsInt> operator-() const;
    constexpr Num operator+() const { return *this; }
    constexpr Num operator~() const { return from_raw(~bits()); }
    constexpr bool operator!() const { return bits() == 0; }

    // shifts keep the type (raw shift, wrapping; >> is arithmetic on signed types)
    constexpr Num operator<<(int sh) const {
        if (sh < 0) return *this >> (sh == INT_MIN ? 128 : -sh);  // -INT_MIN would overflow
        return from_raw(sh >= 128 ? 0 : bits() << sh);
    }
    constexpr Num operator>>(int sh) const {
        if (sh < 0) return *this << (sh == INT_MIN ? 128 : -sh);
        const i128 v = extend(bits(), W, S);
        if (S) return from_raw(u128(sh >= 128 ? (v < 0 ? -1 : 0) : v >> sh));
        return from_raw(sh >= 128 ? 0 : bits() >> sh);
    }
    template <class T, std::enable_if_t<is_num_v<T>, int> = 0>
    constexpr Num operator<<(const T& sh) const {
        return *this << int(sh.to_i128());
    }
    template <class T, std::enable_if_t<is_num_v<T>, int> = 0>
    constexpr Num operator>>(const T& sh) const {
        return *this >> int(sh.to_i128());
    }
    template <class T>
    constexpr Num& operator<<=(const T& sh) {
        return *this = *this << sh;
    }
    template <class T>
    constexpr Num& operator>>=(const T& sh) {
        return *this = *this >> sh;
    }

    // compound assignment: full-precision operation, then quantise into this type
    template <class T>
    constexpr Num& operator+=(const T& o) {
        return *this = Num(*this + detail::addend<Num>(o));
    }
    template <class T>
    constexpr Num& operator-=(const T& o) {
        return *this = Num(*this - detail::addend<Num>(o));
    }
    template <class T>
    constexpr Num& operator*=(const T& o) {
        return *this = Num(*this * o);
    }
    template <class T>
    constexpr Num& operator/=(const T& o) {
        return *this = Num(*this / o);
    }
    template <class T>
    constexpr Num& operator%=(const T& o) {
        return *this = Num(*this % o);
    }
    template <class T>
    constexpr Num& operator&=(const T& o) {
        return *this = Num(*this & o);
    }
    template <class T>
    constexpr Num& operator|=(const T& o) {
        return *this = Num(*this | o);
    }
    template <class T>
    constexpr Num& operator^=(const T& o) {
        return *this = Num(*this ^ o);
    }
    constexpr Num& operator++() { return *this += 1; }
    constexpr Num& operator--() { return *this -= 1; }
    constexpr Num operator++(int) {
        Num t = *this;
        *this += 1;
        return t;
    }
    constexpr Num operator--(int) {
        Num t = *this;
        *this -= 1;
        return t;
    }
};

// ---- result types ---------------------------------------------------------------------------

template <class A, class B>
struct Res {
    static constexpr int F1 = A::fwidth, F2 = B::fwidth, F = cmax(F1, F2);
    static constexpr bool S1 = A::is_signed, S2 = B::is_signed, ints = A::is_int && B::is_int;
    static constexpr int Ia = cmax(A::iwidth + (S2 && !S1), B::iwidth + (S1 && !S2));
    template <int W, int I, bool S>
    using T = Num<W, I, S, ints ? TRN_ZERO : TRN, WRAP, 0, ints>;
    using mul = T<A::width + B::width, A::iwidth + B::iwidth, S1 || S2>;
    using add = T<Ia + 1 + F, Ia + 1, S1 || S2>;
    using sub = T<Ia + 1 + F, Ia + 1, true>;
    using logic = T<Ia + F, Ia, S1 || S2>;
};

namespace detail {
/// The right operand of `acc += o` and `acc -= o`. Where the exact acc + o would need more than
/// 128 bits (a 64 x 64-bit product into a 64-bit accumulator, which the vendor compiles), o is cut
/// to acc's fraction bits + 2, the dropped bits OR'ed into the last one kept ("jamming"): the sum
/// then lies in the same rounding class as the exact one (on the LSB grid, in the half below or
/// above, or exactly at the half), so every quantisation and overflow mode gives the same result.
template <class Acc, class T>
constexpr auto addend(const T& o) {
    if constexpr (!is_num_v<T>) {
        return o;
    } else if constexpr (Res<Acc, T>::Ia + 1 + Res<Acc, T>::F <= kMaxWidth) {
        return o;
    } else {
        constexpr int drop = T::fwidth - (Acc::fwidth + 2);
        static_assert(drop > 0 && T::width - drop >= 1,
                      "spill_hls::fx: acc += x needs more than 128 bits even with x cut to acc's precision");
        using R = Num<T::width - drop, T::iwidth, T::is_signed, TRN, WRAP, 0, false>;
        const u128 b = o.bits();
        const bool sticky = (b & low_mask(drop)) != 0;
        const u128 kept = T::is_signed ? u128(extend(b, T::width, true) >> drop) : (b >> drop);
        return from_bits<R>(kept | u128(sticky));
    }
}
}  // namespace detail

/// The raw bits of a, sign/zero-extended to 128 and aligned to F fractional bits (F >= a's).
template <class A>
constexpr u128 aligned(const A& a, int F) {
    return u128(extend(a.bits(), A::width, A::is_signed)) << (F - A::fwidth);
}

template <int W, int I, bool S, QMode Q, OMode O, int N, bool B>
constexpr Num<W + 1, I + 1, true, B ? TRN_ZERO : TRN, WRAP, 0, B> Num<W, I, S, Q, O, N, B>::operator-()
    const {
    using R = Num<W + 1, I + 1, true, B ? TRN_ZERO : TRN, WRAP, 0, B>;
    return from_bits<R>(u128(0) - u128(extend(bits(), W, S)));
}

template <class A, class B, std::enable_if_t<is_num_v<A> && is_num_v<B>, int> = 0>
constexpr typename Res<A, B>::mul operator*(const A& a, const B& b) {
    return from_bits<typename Res<A, B>::mul>(u128(extend(a.bits(), A::width, A::is_signed)) *
                                              u128(extend(b.bits(), B::width, B::is_signed)));
}
template <class A, class B, std::enable_if_t<is_num_v<A> && is_num_v<B>, int> = 0>
constexpr typename Res<A, B>::add operator+(const A& a, const B& b) {
    constexpr int F = Res<A, B>::F;
    return from_bits<typename Res<A, B>::add>(aligned(a, F) + aligned(b, F));
}
template <class A, class B, std::enable_if_t<is_num_v<A> && is_num_v<B>, int> = 0>
constexpr typename Res<A, B>::sub operator-(const A& a, const B& b) {
    constexpr int F = Res<A, B>::F;
    return from_bits<typename Res<A, B>::sub>(aligned(a, F) - aligned(b, F));
}
template <class A, class B, std::enable_if_t<is_num_v<A> && is_num_v<B>, int> = 0>
constexpr typename Res<A, B>::logic operator&(const A& a, const B& b) {
    constexpr int F = Res<A, B>::F;
    return from_bits<typename Res<A, B>::logic>(aligned(a, F) & aligned(b, F));
}
template <class A, class B, std::enable_if_t<is_num_v<A> && is_num_v<B>, int> = 0>
constexpr typename Res<A, B>::logic operator|(const A& a, const B& b) {
    constexpr int F = Res<A, B>::F;
    return from_bits<typename Res<A, B>::logic>(aligned(a, F) | aligned(b, F));
}
template <class A, class B, std::enable_if_t<is_num_v<A> && is_num_v<B>, int> = 0>
constexpr typename Res<A, B>::logic operator^(const A& a, const B& b) {
    constexpr int F = Res<A, B>::F;
    return from_bits<typename Res<A, B>::logic>(aligned(a, F) ^ aligned(b, F));
}

/// Integer division and remainder (integer types only; C semantics, truncation toward zero).
template <class A, class B, std::enable_if_t<is_num_v<A> && is_num_v<B> && A::is_int && B::is_int, int> = 0>
constexpr Int<cmax(A::width + B::is_signed, 1), A::is_signed || B::is_signed> operator/(const A& a,
                                                                                        const B& b) {
    using R = Int<cmax(A::width + B::is_signed, 1), A::is_signed || B::is_signed>;
    return R(a.to_i128() / b.to_i128());
}
template <class A, class B, std::enable_if_t<is_num_v<A> && is_num_v<B> && A::is_int && B::is_int, int> = 0>
constexpr Int<B::width, A::is_signed> operator%(const A& a, const B& b) {
    // x % -1 is 0; computed directly, since INT128_MIN % -1 overflows in C++
    if (B::is_signed && b.to_i128() == -1) return Int<B::width, A::is_signed>(0);
    return Int<B::width, A::is_signed>(a.to_i128() % b.to_i128());
}

/// Exact comparison of two values: -1, 0, 1.
template <class A, class B>
constexpr int compare(const A& a, const B& b) {
    const Exact x = exact_from_bits(a.bits(), A::width, A::fwidth, A::is_signed);
    const Exact y = exact_from_bits(b.bits(), B::width, B::fwidth, B::is_signed);
    const bool xn = x.neg && x.mag, yn = y.neg && y.mag;
    if (xn != yn) return xn ? -1 : 1;
    // same sign: compare magnitudes aligned to the smaller exponent
    u128 mx = x.mag, my = y.mag;
    int c = 0;
    const int e = x.exp < y.exp ? x.exp : y.exp;
    const int sx = x.exp - e, sy = y.exp - e;
    if (sx && mx && (sx >= 128 || (mx >> (128 - sx)))) c = 1;
    else if (sy && my && (sy >= 128 || (my >> (128 - sy)))) c = -1;
    else {
        mx = sx >= 128 ? 0 : mx << sx;  // a magnitude shifted that far is 0 here (checked above)
        my = sy >= 128 ? 0 : my << sy;
        c = mx == my ? 0 : (mx < my ? -1 : 1);
    }
    return xn ? -c : c;
}

#define SPILL_HLS_FX_CMP(op)                                                              \
    template <class A, class B, std::enable_if_t<is_num_v<A> && is_num_v<B>, int> = 0>    \
    constexpr bool operator op(const A& a, const B& b) {                                  \
        return compare(a, b) op 0;                                                        \
    }                                                                                     \
    template <class A, class T, std::enable_if_t<is_num_v<A> && is_cint_v<T>, int> = 0>   \
    constexpr bool operator op(const A& a, T b) {                                         \
        return compare(a, int_of<T>(b)) op 0;                                             \
    }                                                                                     \
    template <class A, class T, std::enable_if_t<is_num_v<A> && is_cint_v<T>, int> = 0>   \
    constexpr bool operator op(T b, const A& a) {                                         \
        return compare(int_of<T>(b), a) op 0;                                             \
    }                                                                                     \
    template <class A, class T, std::enable_if_t<is_num_v<A> && is_cfloat_v<T>, int> = 0> \
    bool operator op(const A& a, T b) {                                                   \
        return a.to_double() op double(b);                                                \
    }                                                                                     \
    template <class A, class T, std::enable_if_t<is_num_v<A> && is_cfloat_v<T>, int> = 0> \
    bool operator op(T b, const A& a) {                                                   \
        return double(b) op a.to_double();                                                \
    }
SPILL_HLS_FX_CMP(==)
SPILL_HLS_FX_CMP(!=)
SPILL_HLS_FX_CMP(<)
SPILL_HLS_FX_CMP(<=)
SPILL_HLS_FX_CMP(>)
SPILL_HLS_FX_CMP(>=)
#undef SPILL_HLS_FX_CMP

// Mixed operations: a C integer is an ap_int of its width; a float or double makes it double.
#define SPILL_HLS_FX_MIXED(op)                                                          \
    template <class A, class T, std::enable_if_t<is_num_v<A> && is_cint_v<T>, int> = 0> \
    constexpr auto operator op(const A& a, T b) {                                       \
        return a op int_of<T>(b);                                                       \
    }                                                                                   \
    template <class A, class T, std::enable_if_t<is_num_v<A> && is_cint_v<T>, int> = 0> \
    constexpr auto operator op(T b, const A& a) {                                       \
        return int_of<T>(b) op a;                                                       \
    }
#define SPILL_HLS_FX_FLOAT(op)                                                            \
    template <class A, class T, std::enable_if_t<is_num_v<A> && is_cfloat_v<T>, int> = 0> \
    double operator op(const A& a, T b) {                                                 \
        return a.to_double() op double(b);                                                \
    }                                                                                     \
    template <class A, class T, std::enable_if_t<is_num_v<A> && is_cfloat_v<T>, int> = 0> \
    double operator op(T b, const A& a) {                                                 \
        return double(b) op a.to_double();                                                \
    }
SPILL_HLS_FX_MIXED(*)
SPILL_HLS_FX_MIXED(+)
SPILL_HLS_FX_MIXED(-)
SPILL_HLS_FX_MIXED(&)
SPILL_HLS_FX_MIXED(|)
SPILL_HLS_FX_MIXED(^)
SPILL_HLS_FX_MIXED(/)
SPILL_HLS_FX_MIXED(%)
SPILL_HLS_FX_FLOAT(*)
SPILL_HLS_FX_FLOAT(+)
SPILL_HLS_FX_FLOAT(-)
SPILL_HLS_FX_FLOAT(/)
#undef SPILL_HLS_FX_MIXED
#undef SPILL_HLS_FX_FLOAT

/// Printing: fixed types as their double (the stream's own precision applies), integer types
/// as integers.
template <class CharT, class Tr, class A, std::enable_if_t<is_num_v<A>, int> = 0>
std::basic_ostream<CharT, Tr>& operator<<(std::basic_ostream<CharT, Tr>& os, const A& a) {
    if constexpr (A::is_int) {
        if constexpr (A::width <= 64) {
            if constexpr (A::is_signed) os << (long long)a.to_i128();
            else os << (unsigned long long)a.to_i128();
        } else {
            os << a.to_double();
        }
    } else {
        os << a.to_double();
    }
    return os;
}

}  // namespace spill_hls::fx
