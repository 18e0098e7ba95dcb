// The fixed-point emulator: an interpreter of the IR that computes, bit for bit, what the generated
// HLS kernels (hls_templates/firmware/kernels.h) compute, for a batch of spills at once.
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
#include <thread>
#include <vector>

#include "emulator/program.hpp"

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
        : n_out(n_out_), n_in(n_in_), wf_(w.f), bf_(b.raw.empty() ? w.f : b.f), af_(accum), xf_(x),
          w_(w.raw), b_(b.raw), counter_(counter) {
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

/// The emulator of one program for a batch of spills, each with its own state.
class Emulator {
  public:
    Emulator(Program p, int batch, int threads = 1) : p_(std::move(p)), B_(batch), threads_(threads) {
        if (B_ < 1) throw std::invalid_argument("batch must be >= 1");
        if (threads_ < 1) threads_ = 1;
        const int nt = int(p_.tensors.size());
        for (int i = 0; i < nt; ++i) {
            const auto& t = p_.tensors[i];
            if (t.f.W > 64) throw std::invalid_argument("tensor " + t.name + ": wider than 64 bits");
            if (t.size < 1) throw std::invalid_argument("tensor " + t.name + ": size < 1");
            counters_.add(t.name);
            data_.emplace_back(size_t(B_) * t.size, 0);
        }
        c_s_ = counters_.add("s");
        c_out_ = counters_.add("output");
        e_ = find("e");
        if (p_.tensors[e_].f.W != p_.input.W || p_.tensors[e_].f.I != p_.input.I)
            throw std::invalid_argument("tensor e must hold the input precision");
        for (const auto& tb : p_.tables) {
            if (int(tb.values.raw.size()) != tb.size) throw std::invalid_argument("table " + tb.name + ": size");
            if (tb.size < 2 || tb.index_f.S || tb.index_f.W > 30 || (int64_t(1) << tb.index_f.W) != tb.size)
                throw std::invalid_argument("table " + tb.name + ": index format");
        }
        for (const auto& ly : p_.layers) build(ly);
        chk(p_.output.source, "output source");
        if (p_.output.feedback >= 0) chk(p_.output.feedback, "output feedback");
        if (p_.output.f.W > 53 || !p_.output.f.S) throw std::invalid_argument("output format");
        scratch_ = std::max(scratch_, 16);
    }

    Emulator(const Emulator&) = delete;
    Emulator& operator=(const Emulator&) = delete;

    int batch() const { return B_; }
    const Program& program() const { return p_; }
    Counters& counters() { return counters_; }
    void set_misround(bool m) { misround_ = m; }
    bool misround() const { return misround_; }
    void set_threads(int t) { threads_ = std::max(1, t); }
    const std::vector<int64_t>& tensor(int i) const { return data_.at(i); }
    bool all_fast() const {
        for (const auto& l : layers_)
            for (const Mac* m : {&l.mac, &l.mac2})
                if (m->n_out && !(m->fast() && m->checked())) return false;
        return true;
    }

    /// Clear the state of the listed spills (the start of their spill).
    void reset(const std::vector<int64_t>& spills) {
        for (int64_t b : spills) {
            if (b < 0 || b >= B_) throw std::out_of_range("spill index outside the batch");
            for (size_t i = 0; i < data_.size(); ++i) {
                const int n = p_.tensors[i].size;
                std::fill(data_[i].begin() + b * n, data_[i].begin() + (b + 1) * n, 0);
            }
        }
    }

    /// One tick of every spill: s[B] in; action[B] (values) and raw[B] (the action words) out.
    void step(const double* s, double* action, int64_t* raw) {
        const int T = std::min(threads_, B_);
        if (T <= 1) {
            run(0, B_, s, action, raw, counters_);
            return;
        }
        std::vector<Counters> local(T, counters_);
        for (auto& c : local) c.clear();
        std::vector<std::thread> pool;
        const int chunk = (B_ + T - 1) / T;
        for (int t = 0; t < T; ++t) {
            const int b0 = t * chunk, b1 = std::min(B_, b0 + chunk);
            if (b0 >= b1) break;
            pool.emplace_back([=, &local] { run(b0, b1, s, action, raw, local[t]); });
        }
        for (auto& th : pool) th.join();
        for (auto& c : local) counters_.merge(c);
    }

  private:
    struct Layer {
        const LayerSpec* spec;  // into p_ (the emulator is neither copied nor moved)
        Mac mac, mac2;  // gru: ih, hh
        int c_acc = -1, c_pre = -1;
        int n_in = 0;
    };

    Program p_;
    int B_, threads_;
    bool misround_ = false;
    std::vector<std::vector<int64_t>> data_;
    Counters counters_;
    std::vector<Layer> layers_;
    int c_s_ = -1, c_out_ = -1, e_ = -1, scratch_ = 0;

    int find(const std::string& n) const {
        for (size_t i = 0; i < p_.tensors.size(); ++i)
            if (p_.tensors[i].name == n) return int(i);
        throw std::invalid_argument("no tensor named " + n);
    }
    void chk(int i, const std::string& where) const {
        if (i < 0 || i >= int(p_.tensors.size())) throw std::invalid_argument(where + ": bad tensor index");
    }
    const Format& fmt(int i) const { return p_.tensors[i].f; }

    void build(const LayerSpec& ly) {
        Layer L;
        L.spec = &ly;
        for (int i : ly.inputs) {
            chk(i, ly.name);
            L.n_in += p_.tensors[i].size;
        }
        if (ly.inputs.empty()) throw std::invalid_argument(ly.name + ": no inputs");
        chk(ly.output, ly.name);
        const Format& xf = fmt(ly.inputs[0]);
        L.c_acc = counters_.add(ly.name + ".accum");
        const int n_out = p_.tensors[ly.output].size;
        if (ly.op == "dense") {
            L.mac = Mac(ly.weight, ly.bias, ly.accum, xf, n_out, L.n_in, L.c_acc, ly.name);
        } else if (ly.op == "conv1d_stream") {
            chk(ly.buffer, ly.name);
            if (ly.c_in != L.n_in || ly.c_out != n_out || ly.kernel < 1 || ly.dilation < 1 ||
                p_.tensors[ly.buffer].size != int64_t(ly.c_in) * ((int64_t(ly.kernel) - 1) * ly.dilation + 1))
                throw std::invalid_argument(ly.name + ": conv shapes");
            L.mac = Mac(ly.weight, ly.bias, ly.accum, xf, n_out, ly.c_in * ly.kernel, L.c_acc, ly.name);
        } else if (ly.op == "gru") {
            const int H = ly.hidden;
            if (n_out != H) throw std::invalid_argument(ly.name + ": hidden size");
            if (ly.sigmoid < 0 || ly.tanh < 0 || ly.sigmoid >= int(p_.tables.size()) ||
                ly.tanh >= int(p_.tables.size()))
                throw std::invalid_argument(ly.name + ": tables");
            L.mac = Mac(ly.w_ih, ly.b_ih, ly.accum, xf, 3 * H, L.n_in, L.c_acc, ly.name);
            L.mac2 = Mac(ly.w_hh, ly.b_hh, ly.accum, fmt(ly.output), 3 * H, H, L.c_acc, ly.name);
            L.c_pre = counters_.add(ly.name + ".preact");
            const Shape acc = shape(ly.accum), tab = shape(ly.table), st = shape(fmt(ly.output));
            need(add_shape(acc, mul_shape(tab, acc)), ly.name);
            need(add_shape(tab, mul_shape(tab, add_shape(st, tab))), ly.name);
        } else if (ly.op == "pid") {
            chk(ly.integral, ly.name);
            chk(ly.prev_error, ly.name);
            if (ly.gains.raw.size() != 3 || ly.limit.raw.size() != 1)
                throw std::invalid_argument(ly.name + ": gains / limit");
        } else {
            throw std::invalid_argument(ly.name + ": unknown op " + ly.op);
        }
        scratch_ = std::max(scratch_, 8 * std::max(n_out, L.n_in) + 8 * L.mac.n_in + 64);
        layers_.push_back(std::move(L));
    }

    int64_t lookup(const TableSpec& tb, const Val& x, const Quantiser& q) const {
        const i128 idx = q(tb.index_f, add(x, Val{tb.range, 0}), -1);
        // the index type holds [0, size - 1] by construction (checked in the constructor); .at() keeps
        // a violated invariant an exception rather than an out-of-bounds read
        return tb.values.raw.at(size_t(idx));
    }

    void run(int b0, int b1, const double* s, double* action, int64_t* raw, Counters& counters) {
        Quantiser q;
        q.misround = misround_;
        q.counters = &counters;
        std::vector<int64_t> x(scratch_);
        std::vector<i128> acc(scratch_), acc2(scratch_);
        std::vector<double> tmp(2 * size_t(scratch_));
        std::vector<int64_t> gate(scratch_);
        const Format& inf = p_.input;
        for (int b = b0; b < b1; ++b) {
            const i128 sq = q.from_double(inf, s[b], c_s_);
            data_[e_][b] = int64_t(q(inf, sub(Val{sq, inf.F()}, Val{1, 0}), e_));
            for (const Layer& L : layers_) {
                const LayerSpec& ly = *L.spec;
                int n = 0;  // gather the inputs (one precision: a copy)
                for (int i : ly.inputs) {
                    const int sz = p_.tensors[i].size;
                    std::copy_n(data_[i].data() + size_t(b) * sz, sz, x.data() + n);
                    n += sz;
                }
                const Format& of = fmt(ly.output);
                int64_t* out = data_[ly.output].data() + size_t(b) * p_.tensors[ly.output].size;
                if (ly.op == "dense") {
                    L.mac.run(x.data(), acc.data(), q, tmp.data());
                    finish(L, acc.data(), out, of, q);
                } else if (ly.op == "conv1d_stream") {
                    const int len = (ly.kernel - 1) * ly.dilation + 1;
                    int64_t* buf = data_[ly.buffer].data() + size_t(b) * ly.c_in * len;
                    for (int i = 0; i < ly.c_in; ++i) {
                        int64_t* bi = buf + size_t(i) * len;
                        std::copy(bi + 1, bi + len, bi);
                        bi[len - 1] = x[i];
                    }
                    int64_t* taps = x.data() + ly.c_in;
                    for (int i = 0; i < ly.c_in; ++i)
                        for (int j = 0; j < ly.kernel; ++j)
                            taps[i * ly.kernel + j] = buf[size_t(i) * len + size_t(j) * ly.dilation];
                    L.mac.run(taps, acc.data(), q, tmp.data());
                    finish(L, acc.data(), out, of, q);
                } else if (ly.op == "gru") {
                    gru(L, x.data(), out, acc.data(), acc2.data(), tmp.data(), gate.data(), q);
                } else {
                    pid(L, b, out, q);
                }
            }
            // output stage: clamp to [-bound, bound] in the output format
            const OutputSpec& os = p_.output;
            const Format& yf = fmt(os.source);
            const Val y{data_[os.source][size_t(b) * p_.tensors[os.source].size], yf.F()};
            const Val bound{os.bound_raw, os.f.F()};
            i128 a;
            if (cmp(y, bound) > 0) a = q(os.f, bound, c_out_);
            else if (cmp(y, neg(bound)) < 0) a = q(os.f, neg(bound), c_out_);
            else a = q(os.f, y, c_out_);
            if (os.feedback >= 0) data_[os.feedback][b] = int64_t(a);
            raw[b] = int64_t(a);
            action[b] = std::ldexp(double(int64_t(a)), -os.f.F());
        }
    }

    void finish(const Layer& L, const i128* acc, int64_t* out, const Format& of, const Quantiser& q) const {
        const LayerSpec& ly = *L.spec;
        const int Fa = ly.accum.F();
        const int c = ly.output;
        for (int o = 0; o < L.mac.n_out; ++o) {
            i128 a = acc[o];
            if (ly.relu && a < 0) a = 0;
            out[o] = int64_t(q(of, Val{a, Fa}, c));
        }
    }

    void gru(const Layer& L, const int64_t* x, int64_t* h, i128* ax, i128* ah, double* tmp, int64_t* g,
             const Quantiser& q) const {
        const LayerSpec& ly = *L.spec;
        const int H = ly.hidden, Fa = ly.accum.F(), Ft = ly.table.F(), Fs = fmt(ly.output).F();
        const int Fp = ly.act.F();
        L.mac.run(x, ax, q, tmp);
        L.mac2.run(h, ah, q, tmp);
        const TableSpec& sg = p_.tables[ly.sigmoid];
        const TableSpec& th = p_.tables[ly.tanh];
        int64_t* r = g;
        int64_t* z = g + H;
        int64_t* nn = g + 2 * H;
        for (int i = 0; i < H; ++i) {
            const i128 pr = q(ly.act, add(Val{ax[i], Fa}, Val{ah[i], Fa}), L.c_pre);
            const i128 pz = q(ly.act, add(Val{ax[H + i], Fa}, Val{ah[H + i], Fa}), L.c_pre);
            r[i] = lookup(sg, Val{pr, Fp}, q);
            z[i] = lookup(sg, Val{pz, Fp}, q);
            const i128 pn = q(ly.act, add(Val{ax[2 * H + i], Fa}, mul(Val{r[i], Ft}, Val{ah[2 * H + i], Fa})), L.c_pre);
            nn[i] = lookup(th, Val{pn, Fp}, q);
        }
        const Format& sf = fmt(ly.output);
        for (int i = 0; i < H; ++i) {
            const Val n{nn[i], Ft};
            h[i] = int64_t(q(sf, add(n, mul(Val{z[i], Ft}, sub(Val{h[i], Fs}, n))), ly.output));
        }
    }

    void pid(const Layer& L, int b, int64_t* out, const Quantiser& q) {
        const LayerSpec& ly = *L.spec;
        const Format& ef = fmt(ly.inputs[0]);
        const Format& sf = fmt(ly.integral);
        const Format& pf = fmt(ly.prev_error);
        const Format& yf = fmt(ly.output);
        const Format& gf = ly.gains.f;
        const Format& af = ly.accum;
        const Val e{data_[ly.inputs[0]][b], ef.F()};
        int64_t& integral = data_[ly.integral][b];
        int64_t& prev = data_[ly.prev_error][b];
        const Val I{integral, sf.F()};
        const Val lim{ly.limit.raw[0], ly.limit.f.F()};
        const Val sum = add(I, e);
        i128 cand;
        if (cmp(sum, lim) > 0) cand = q(sf, lim, ly.integral);
        else if (cmp(sum, neg(lim)) < 0) cand = q(sf, neg(lim), ly.integral);
        else cand = q(sf, sum, ly.integral);
        const int c_acc = L.c_acc;
        i128 acc = q(af, mul(Val{ly.gains.raw[0], gf.F()}, e), c_acc);
        acc = q(af, add(Val{acc, af.F()}, mul(Val{ly.gains.raw[1], gf.F()}, Val{cand, sf.F()})), c_acc);
        acc = q(af, add(Val{acc, af.F()}, mul(Val{ly.gains.raw[2], gf.F()}, sub(e, Val{prev, pf.F()}))), c_acc);
        const i128 u = q(yf, neg(Val{acc, af.F()}), ly.output);
        // the bound, ACTION_BOUND (output format) as the layer's result type
        const i128 bnd = q(yf, Val{p_.output.bound_raw, p_.output.f.F()}, -1);
        const Val U{u, yf.F()}, Bd{bnd, yf.F()};
        if (!(cmp(U, Bd) > 0 || cmp(U, neg(Bd)) < 0)) integral = int64_t(cand);
        prev = int64_t(q(pf, e, -1));
        out[0] = int64_t(u);
    }
};

}  // namespace spill_hls::emu
