// gru: mirrors kernels.h `gru` (IR.md section 4, `gru`): PyTorch GRUCell, gate order (r, z, n),
// reset-after. The gate pre-activations are cast to `activation`, looked up in the sigmoid and
// tanh tables (IR.md section 5, kernels.h `lookup`) as `table` values; h = n + z * (h - n).
#pragma once

#include "emulator/arith.hpp"

namespace spill_hls::emu {

struct Gru {
    static constexpr const char* OP = "gru";
    int n_in = 0, hidden = 0;
    Format activation, table;
    Const w_ih, w_hh, b_ih, b_hh;
    int sigmoid = -1, tanh = -1;  // table indices

    template <class Fields>
    static Gru read(const Fields& f) {
        Gru g;
        g.n_in = f.integer("n_in");
        g.hidden = f.integer("hidden");
        g.activation = f.precision("activation");
        g.table = f.precision("table");
        g.w_ih = f.constant("w_ih");
        g.w_hh = f.constant("w_hh");
        g.b_ih = f.constant("b_ih");
        g.b_hh = f.constant("b_hh");
        g.sigmoid = f.table("sigmoid");
        g.tanh = f.table("tanh");
        return g;
    }

    void build(Built& L, const LayerHead& ly, Net& net) const {
        const int H = hidden;
        if (net.size(ly.output) != H || n_in != L.n_in)
            throw std::invalid_argument(ly.name + ": hidden size");
        const int nt = int(net.tables.size());
        if (sigmoid < 0 || tanh < 0 || sigmoid >= nt || tanh >= nt)
            throw std::invalid_argument(ly.name + ": tables");
        L.mac = Mac(w_ih, b_ih, ly.accum, net.format(ly.inputs[0]), 3 * H, L.n_in, L.c_acc, ly.name);
        L.mac2 = Mac(w_hh, b_hh, ly.accum, net.format(ly.output), 3 * H, H, L.c_acc, ly.name);
        L.c_pre = net.counters.add(ly.name + ".preact");
        const Shape acc = shape(ly.accum), tab = shape(table), st = shape(net.format(ly.output));
        need(add_shape(acc, mul_shape(tab, acc)), ly.name);
        need(add_shape(tab, mul_shape(tab, add_shape(st, tab))), ly.name);
    }

    static int64_t lookup(const TableSpec& tb, const Val& x, const Quantiser& q) {
        const i128 idx = q(tb.index_precision, add(x, Val{tb.range, 0}), -1);
        // the index type holds [0, size - 1] by construction (checked when the emulator is built);
        // .at() keeps a violated invariant an exception rather than an out-of-bounds read
        return tb.values.raw.at(size_t(idx));
    }

    void run(const Built& L, const LayerHead& ly, int64_t* x, int64_t* h, const Tick& t) const {
        const Quantiser& q = t.q;
        const int H = hidden, Fa = ly.accum.F(), Ft = table.F(), Fs = t.format(ly.output).F();
        const int Fp = activation.F();
        i128* ax = t.acc;
        i128* ah = t.acc2;
        L.mac.run(x, ax, q, t.tmp);
        L.mac2.run(h, ah, q, t.tmp);
        const TableSpec& sg = t.tables[size_t(sigmoid)];
        const TableSpec& th = t.tables[size_t(tanh)];
        int64_t* r = t.gate;
        int64_t* z = t.gate + H;
        int64_t* nn = t.gate + 2 * H;
        for (int i = 0; i < H; ++i) {
            const i128 pr = q(activation, add(Val{ax[i], Fa}, Val{ah[i], Fa}), L.c_pre);
            const i128 pz = q(activation, add(Val{ax[H + i], Fa}, Val{ah[H + i], Fa}), L.c_pre);
            r[i] = lookup(sg, Val{pr, Fp}, q);
            z[i] = lookup(sg, Val{pz, Fp}, q);
            const i128 pn = q(
                activation, add(Val{ax[2 * H + i], Fa}, mul(Val{r[i], Ft}, Val{ah[2 * H + i], Fa})), L.c_pre);
            nn[i] = lookup(th, Val{pn, Fp}, q);
        }
        const Format& sf = t.format(ly.output);
        for (int i = 0; i < H; ++i) {
            const Val n{nn[i], Ft};
            h[i] = int64_t(q(sf, add(n, mul(Val{z[i], Ft}, sub(Val{h[i], Fs}, n))), ly.output));
        }
    }
};

}  // namespace spill_hls::emu
