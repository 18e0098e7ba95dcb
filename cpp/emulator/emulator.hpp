// The fixed-point emulator: an interpreter of the IR that computes, bit for bit, what the generated
// HLS kernels (hls_templates/firmware/kernels.h) compute, for a batch of spills at once. Each op's
// kernel is in emulator/ops/<op>.hpp (opening with the kernels.h function and the IR.md section it
// mirrors), the arithmetic they share in emulator/arith.hpp; this file runs the tick of IR.md
// section 3: reset, input, the layers in order, the output stage.
#pragma once

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "emulator/arith.hpp"
#include "emulator/program.hpp"

namespace spill_hls::emu {

/// The emulator of one program for a batch of spills, each with its own state.
class Emulator {
  public:
    Emulator(Program p, int batch, int threads = 1) : p_(std::move(p)), B_(batch), threads_(threads) {
        if (B_ < 1) throw std::invalid_argument("batch must be >= 1");
        if (threads_ < 1) threads_ = 1;
        const int nt = int(p_.tensors.size());
        for (int i = 0; i < nt; ++i) {
            const auto& t = p_.tensors[i];
            if (t.precision.W > 64) throw std::invalid_argument("tensor " + t.name + ": wider than 64 bits");
            if (t.size < 1) throw std::invalid_argument("tensor " + t.name + ": size < 1");
            counters_.add(t.name);
            data_.emplace_back(size_t(B_) * t.size, 0);
        }
        c_s_ = counters_.add("s");
        c_out_ = counters_.add("output");
        e_ = find("e");
        if (p_.tensors[e_].precision.W != p_.input_precision.W ||
            p_.tensors[e_].precision.I != p_.input_precision.I)
            throw std::invalid_argument("tensor e must hold the input precision");
        for (const auto& tb : p_.tables) {
            if (int(tb.values.raw.size()) != tb.size)
                throw std::invalid_argument("table " + tb.name + ": size");
            const Format& ix = tb.index_precision;
            if (tb.size < 2 || ix.S || ix.W > 30 || (int64_t(1) << ix.W) != tb.size)
                throw std::invalid_argument("table " + tb.name + ": index format");
        }
        for (const auto& ly : p_.layers) build(ly);
        for (const Built& l : layers_) fstate_.emplace_back(size_t(B_) * size_t(l.n_float), 0.0f);
        reset_pending_.assign(size_t(B_), 1);
        chk(p_.output.source, "output source");
        if (p_.output.feedback >= 0) chk(p_.output.feedback, "output feedback");
        if (p_.output.precision.W > 53 || !p_.output.precision.S)
            throw std::invalid_argument("output format");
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
        for (const Built& l : layers_)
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
            for (size_t li = 0; li < layers_.size(); ++li) {
                const int n = layers_[li].n_float;
                std::fill(fstate_[li].begin() + b * n, fstate_[li].begin() + (b + 1) * n, 0.0f);
            }
            reset_pending_[size_t(b)] = 1;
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
    Program p_;
    int B_, threads_;
    bool misround_ = false;
    std::vector<std::vector<int64_t>> data_;
    Counters counters_;
    std::vector<Built> layers_;               // one per p_.layers
    std::vector<std::vector<float>> fstate_;  // per layer: Built::n_float floats per spill
    std::vector<char> reset_pending_;         // per spill: its next tick is its spill's first
    int c_s_ = -1, c_out_ = -1, e_ = -1, scratch_ = 0;

    int find(const std::string& n) const {
        for (size_t i = 0; i < p_.tensors.size(); ++i)
            if (p_.tensors[i].name == n) return int(i);
        throw std::invalid_argument("no tensor named " + n);
    }
    void chk(int i, const std::string& where) const {
        if (i < 0 || i >= int(p_.tensors.size())) throw std::invalid_argument(where + ": bad tensor index");
    }
    const Format& fmt(int i) const { return p_.tensors[i].precision; }

    void build(const LayerSpec& ly) {
        Built L;
        if (ly.inputs.empty()) throw std::invalid_argument(ly.name + ": no inputs");
        for (int i : ly.inputs) {
            chk(i, ly.name);
            L.n_in += p_.tensors[i].size;
        }
        chk(ly.output, ly.name);
        L.c_acc = counters_.add(ly.name + ".accum");
        Net net{p_.tensors, p_.tables, counters_};
        std::visit([&](const auto& op) { op.build(L, ly, net); }, ly.fields);
        const int n_out = p_.tensors[ly.output].size;
        scratch_ = std::max(scratch_, 8 * std::max(n_out, L.n_in) + 8 * L.mac.n_in + 64);
        layers_.push_back(std::move(L));
    }

    void run(int b0, int b1, const double* s, double* action, int64_t* raw, Counters& counters) {
        Quantiser q;
        q.misround = misround_;
        q.counters = &counters;
        std::vector<int64_t> x(scratch_);
        std::vector<i128> acc(scratch_), acc2(scratch_);
        std::vector<double> tmp(2 * size_t(scratch_));
        std::vector<int64_t> gate(scratch_);
        const Format& inf = p_.input_precision;
        for (int b = b0; b < b1; ++b) {
            const i128 sq = q.from_double(inf, s[b], c_s_);
            data_[e_][b] = int64_t(q(inf, sub(Val{sq, inf.F()}, Val{1, 0}), e_));
            Tick tick{p_.tensors, p_.tables,  p_.output,   data_,      b,
                      q,          acc.data(), acc2.data(), tmp.data(), gate.data()};
            for (size_t li = 0; li < layers_.size(); ++li) {
                const LayerSpec& ly = p_.layers[li];
                int n = 0;  // gather the inputs (one precision: a copy)
                for (int i : ly.inputs) {
                    const int sz = p_.tensors[i].size;
                    std::copy_n(data_[i].data() + size_t(b) * sz, sz, x.data() + n);
                    n += sz;
                }
                int64_t* out = tick.at(ly.output);
                tick.fstate = fstate_[li].data() + size_t(b) * size_t(layers_[li].n_float);
                tick.reset = reset_pending_[size_t(b)] != 0;
                // dispatch on the op's variant index (no string compares per tick)
                std::visit([&](const auto& op) { op.run(layers_[li], ly, x.data(), out, tick); }, ly.fields);
            }
            reset_pending_[size_t(b)] = 0;
            // output stage: clamp to [-bound, bound] in the output format
            const OutputSpec& os = p_.output;
            const Format& yf = fmt(os.source);
            const Val y{data_[os.source][size_t(b) * p_.tensors[os.source].size], yf.F()};
            const Val bound{os.bound_raw, os.precision.F()};
            i128 a;
            if (cmp(y, bound) > 0) a = q(os.precision, bound, c_out_);
            else if (cmp(y, neg(bound)) < 0) a = q(os.precision, neg(bound), c_out_);
            else a = q(os.precision, y, c_out_);
            if (os.feedback >= 0) data_[os.feedback][b] = int64_t(a);
            raw[b] = int64_t(a);
            action[b] = std::ldexp(double(int64_t(a)), -os.precision.F());
        }
    }
};

}  // namespace spill_hls::emu
