// The emulator's arithmetic, shared by the op kernels (emulator/ops/<op>.hpp): exact values (Val),
// the one run-time quantiser with overflow counting (Quantiser), the widths of ap_fixed's
// full-precision results (Shape), the multiply-accumulate block of dense, GRU and conv (Mac), and
// what a kernel is built with (Net) and runs in (Tick).
//
// Values are exact: a value is an integer v times 2^-F (Val); sums and products of Vals are
// computed exactly (as ap_fixed's full-precision operators are), and every assignment to a
// typed variable goes through the fixed-point core's one run-time quantiser (fx::quantise).
// The multiply-accumulate loops take a fast path where it provably computes the same bits:
// when the accumulator neither rounds (its fraction bits cover the products' and the bias's)
// nor can overflow (a bound on sum |w| |x|, static or per spill), every partial sum is an
// integer below 2^53 and is carried exactly in a double; otherwise each step is quantised in
// order, as the kernel's loop does.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "emulator/parts.hpp"

namespace spill_hls::emu {

using fx::i128;
using fx::u128;

/// An exact value v * 2^-F.
struct Val {
    i128 v;
    int F;
};

inline i128 shl(i128 v, int s) { return s <= 0 ? v : i128(u128(v) << s); }
inline Val add(const Val& a, const Val& b) {
    const int F = std::max(a.F, b.F);
    return {shl(a.v, F - a.F) + shl(b.v, F - b.F), F};
}
inline Val sub(const Val& a, const Val& b) {
    const int F = std::max(a.F, b.F);
    return {shl(a.v, F - a.F) - shl(b.v, F - b.F), F};
}
inline Val mul(const Val& a, const Val& b) { return {a.v * b.v, a.F + b.F}; }
inline Val neg(const Val& a) { return {-a.v, a.F}; }
inline int cmp(const Val& a, const Val& b) {
    const Val d = sub(a, b);
    return d.v < 0 ? -1 : (d.v > 0 ? 1 : 0);
}

/// Overflow events of one variable, by the kind its overflow mode gives.
struct Counters {
    std::vector<std::string> names;
    std::vector<int64_t> saturations, wraps;
    int add(const std::string& n) {
        names.push_back(n);
        saturations.push_back(0);
        wraps.push_back(0);
        return int(names.size()) - 1;
    }
    void clear() {
        std::fill(saturations.begin(), saturations.end(), 0);
        std::fill(wraps.begin(), wraps.end(), 0);
    }
    void merge(const Counters& o) {
        for (size_t i = 0; i < names.size(); ++i) {
            saturations[i] += o.saturations[i];
            wraps[i] += o.wraps[i];
        }
    }
};

/// The quantisation of one tick: the core's quantiser, with overflow counting and the test-only
/// mis-rounding switch (rounding modes become truncation and truncation becomes rounding).
struct Quantiser {
    bool misround = false;
    Counters* counters = nullptr;

    Format mode(const Format& f) const {
        if (!misround) return f;
        Format g = f;
        g.q = (f.q == fx::TRN || f.q == fx::TRN_ZERO) ? fx::RND : fx::TRN;
        return g;
    }

    static fx::Exact exact(const Val& x) {
        fx::Exact e;
        e.neg = x.v < 0;
        e.mag = e.neg ? u128(0) - u128(x.v) : u128(x.v);
        e.exp = -x.F;
        if (e.mag == 0) e.neg = false;
        return e;
    }

    /// Can the quantised integer of x fall outside f's range? (false only when it cannot)
    static bool may_overflow(const Format& f, const Val& x) {
        if (f.W >= 127) return false;
        const u128 kmax = f.S ? (u128(1) << (f.W - 1)) - 1 : (u128(1) << f.W) - 1;
        if (x.v < 0 && !f.S) return true;
        const u128 mag = x.v < 0 ? u128(0) - u128(x.v) : u128(x.v);
        const int d = x.F - f.F();
        if (d >= 0) {
            const u128 fl = d >= 128 ? 0 : mag >> d;
            return fl >= kmax;  // rounding adds at most one
        }
        if (-d >= 127) return mag != 0;
        return mag > (kmax >> -d);
    }

    /// Raw integer (sign- or zero-extended) of x assigned to a variable of format f.
    i128 operator()(const Format& f, const Val& x, int counter) const {
        const Format g = mode(f);
        const fx::Exact e = exact(x);
        const i128 r = fx::extend(fx::quantise(g, e), f.W, f.S);
        if (counter >= 0 && may_overflow(f, x)) count(f, g, e, counter);
        return r;
    }

    i128 from_double(const Format& f, double d, int counter) const {
        const Format g = mode(f);
        const fx::Exact e = fx::exact_from_double(d);
        const i128 r = fx::extend(fx::quantise(g, e), f.W, f.S);
        if (counter >= 0) count(f, g, e, counter);
        return r;
    }

    void count(const Format& f, const Format& g, const fx::Exact& e, int counter) const {
        if (!counters || f.W >= 127) return;
        // the rounded integer, in a format of the same LSB that cannot overflow
        const Format wide{128, 128 - f.F(), true, g.q, fx::SAT, 0};
        const i128 k = fx::extend(fx::quantise(wide, e), 128, true);
        const i128 kmax = f.S ? (i128(1) << (f.W - 1)) - 1 : (i128(1) << f.W) - 1;
        const i128 kmin = f.S ? -(i128(1) << (f.W - 1)) : 0;
        if (k > kmax || k < kmin) {
            if (f.o == fx::WRAP || f.o == fx::WRAP_SM) counters->wraps[counter]++;
            else counters->saturations[counter]++;
        }
    }
};

/// Widths of ap_fixed's full-precision results, to refuse what i128 cannot hold exactly.
struct Shape {
    int W, I;
    int F() const { return W - I; }
};
inline Shape shape(const Format& f) { return {f.W, f.I}; }
inline Shape mul_shape(Shape a, Shape b) { return {a.W + b.W, a.I + b.I}; }
inline Shape add_shape(Shape a, Shape b) {
    const int I = std::max(a.I, b.I) + 2, F = std::max(a.F(), b.F());  // +1 sign, +1 carry
    return {I + F, I};
}
inline void need(Shape s, const std::string& where) {
    if (s.W > 126)
        throw std::invalid_argument(where + ": an intermediate result needs " + std::to_string(s.W) +
                                    " bits; at most 126 are supported");
}

/// One multiply-accumulate block: acc[o] = accum(bias[o]); acc[o] = accum(acc[o] + w[o][j] x[j])
/// for j in order (the dense, GRU and conv kernels' loops).
class Mac {
  public:
    int n_out = 0, n_in = 0;

    Mac() = default;
    Mac(const Const& w, const Const& b, const Format& accum, const Format& x, int n_out_, int n_in_,
        int counter, const std::string& where)
        : n_out(n_out_),
          n_in(n_in_),
          wf_(w.precision),
          bf_(b.raw.empty() ? w.precision : b.precision),
          af_(accum),
          xf_(x),
          w_(w.raw),
          b_(b.raw),
          counter_(counter) {
        if (int(w_.size()) != n_out * n_in) throw std::invalid_argument(where + ": weight size");
        if (b_.empty()) b_.assign(n_out, 0);
        if (int(b_.size()) != n_out) throw std::invalid_argument(where + ": bias size");
        need(add_shape(shape(af_), mul_shape(shape(wf_), shape(xf_))), where);
        need(add_shape(shape(af_), shape(bf_)), where);
        prepare();
    }

    /// acc (n_out values, in the accumulator's raw units) for one spill's input x (n_in raws).
    void run(const int64_t* x, i128* acc, const Quantiser& q, double* tmp) const {
        if (fast_) {
            for (int o = 0; o < n_out; ++o) tmp[o] = bu_[o];
            for (int j = 0; j < n_in; ++j) {
                const double xj = double(x[j]);
                if (xj != 0.0) axpy(tmp, wt_.data() + size_t(j) * n_out, xj, n_out);
            }
            bool ok = checked_;
            if (!ok) {
                double* ab = tmp + n_out;
                for (int o = 0; o < n_out; ++o) ab[o] = babs_[o];
                for (int j = 0; j < n_in; ++j) {
                    const double xj = std::fabs(double(x[j]));
                    if (xj != 0.0) axpy(ab, wabs_.data() + size_t(j) * n_out, xj, n_out);
                }
                ok = true;
                for (int o = 0; o < n_out && ok; ++o) ok = ab[o] <= limit_;
            }
            if (ok) {
                for (int o = 0; o < n_out; ++o) acc[o] = shl(i128(int64_t(tmp[o])), af_.F() - fu_);
                return;
            }
        }
        slow(x, acc, q);
    }

    bool fast() const { return fast_; }
    bool checked() const { return checked_; }

  private:
    Format wf_, bf_, af_, xf_;
    std::vector<int64_t> w_, b_;
    int counter_ = -1;
    bool fast_ = false, checked_ = false;
    int fu_ = 0;
    std::vector<double> wt_, wabs_, bu_, babs_;  // weights transposed (n_in x n_out), scaled
    double limit_ = 0;

    static void axpy(double* __restrict y, const double* __restrict w, double x, int n) {
        for (int o = 0; o < n; ++o) y[o] += w[o] * x;
    }

    void slow(const int64_t* x, i128* acc, const Quantiser& q) const {
        const int Fa = af_.F(), Fw = wf_.F(), Fx = xf_.F();
        for (int o = 0; o < n_out; ++o) {
            i128 a = q(af_, Val{b_[o], bf_.F()}, counter_);
            const int64_t* w = w_.data() + size_t(o) * n_in;
            for (int j = 0; j < n_in; ++j)
                a = q(af_, add(Val{a, Fa}, mul(Val{w[j], Fw}, Val{x[j], Fx})), counter_);
            acc[o] = a;
        }
    }

    void prepare() {
        const int Fp = wf_.F() + xf_.F(), Fb = bf_.F(), Fa = af_.F();
        fu_ = std::max(Fp, Fb);
        if (Fa < fu_ || xf_.W > 53 || wf_.W > 53 || bf_.W > 53 || af_.W > 120) return;
        if (fu_ - Fp > 52 || fu_ - Fb > 52) return;
        const double two53 = 9007199254740992.0;
        wt_.assign(size_t(n_in) * n_out, 0.0);
        wabs_.assign(size_t(n_in) * n_out, 0.0);
        bu_.assign(n_out, 0.0);
        babs_.assign(n_out, 0.0);
        // |accumulator| limit in units of 2^-fu: every partial sum within it is exact
        const u128 kmax = (u128(1) << (af_.W - 1)) - 1;
        const int sh = Fa - fu_;
        const u128 lim = sh >= 127 ? 0 : kmax >> sh;
        const u128 lim53 = (u128(1) << 53) - 1;
        const u128 L = std::min(lim, lim53);
        limit_ = double(uint64_t(L));
        const u128 xmax = xf_.S ? u128(1) << (xf_.W - 1) : (u128(1) << xf_.W) - 1;
        bool all = true;
        for (int o = 0; o < n_out; ++o) {
            const double bv = std::ldexp(double(b_[o]), fu_ - Fb);
            if (std::fabs(bv) >= two53) return;
            bu_[o] = bv;
            babs_[o] = std::fabs(bv);
            u128 bound = u128(std::fabs(bv));
            for (int j = 0; j < n_in; ++j) {
                const double wv = std::ldexp(double(w_[size_t(o) * n_in + j]), fu_ - Fp);
                if (std::fabs(wv) >= two53) return;
                wt_[size_t(j) * n_out + o] = wv;
                wabs_[size_t(j) * n_out + o] = std::fabs(wv);
                bound += u128(std::fabs(wv)) * xmax;  // < 2^106 per term
            }
            if (bound > L) all = false;
        }
        fast_ = true;
        checked_ = all;
    }
};

/// A dense or conv layer's results: acc (accumulator raws) -> relu -> the output tensor's type.
inline void finish(const Mac& mac, const Format& accum, Activation act, const i128* acc, int64_t* out,
                   const Format& of, int counter, const Quantiser& q) {
    const int Fa = accum.F();
    for (int o = 0; o < mac.n_out; ++o) {
        i128 a = acc[o];
        if (act == Activation::relu && a < 0) a = 0;
        out[o] = int64_t(q(of, Val{a, Fa}, counter));
    }
}

/// A layer's kernel as built: its multiply-accumulate blocks, overflow counters and input size.
struct Built {
    Mac mac, mac2;  // gru: ih, hh
    int c_acc = -1, c_pre = -1;
    int n_in = 0;
    int n_float = 0;  // floats of state per spill the op keeps itself (observer)
};

/// What a kernel is built against: the program's tensors and tables, and the overflow counters.
struct Net {
    const std::vector<TensorSpec>& tensors;
    const std::vector<TableSpec>& tables;
    Counters& counters;

    const Format& format(int i) const { return tensors[size_t(i)].precision; }
    int size(int i) const { return tensors[size_t(i)].size; }
    void chk(int i, const std::string& where) const {
        if (i < 0 || i >= int(tensors.size())) throw std::invalid_argument(where + ": bad tensor index");
    }
};

/// One spill's tick, as a kernel sees it: every tensor's words of spill b, scratch and the quantiser.
struct Tick {
    const std::vector<TensorSpec>& tensors;
    const std::vector<TableSpec>& tables;
    const OutputSpec& output;
    std::vector<std::vector<int64_t>>& data;
    int b;
    const Quantiser& q;
    i128 *acc, *acc2;
    double* tmp;
    int64_t* gate;
    float* fstate = nullptr;  // this layer's floats of spill b (Built::n_float of them)
    bool reset = false;       // the first tick of spill b's spill (its state was just cleared)

    int64_t* at(int i) const { return data[size_t(i)].data() + size_t(b) * size_t(tensors[size_t(i)].size); }
    const Format& format(int i) const { return tensors[size_t(i)].precision; }
};

/// A dense or conv layer's `activation` field.
template <class Fields>
Activation read_activation(const Fields& f, const char* k) {
    const std::string a = f.text(k);
    if (a == "linear") return Activation::linear;
    if (a == "relu") return Activation::relu;
    f.fail(k, "'" + a.substr(0, 40) + "' is not linear or relu");
}

}  // namespace spill_hls::emu
