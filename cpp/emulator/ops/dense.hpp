// dense: mirrors kernels.h `dense` (IR.md section 4, `dense`). For each output o:
// acc = accum(bias[o]); acc = accum(acc + weight[o][j] * x[j]) for j in order; y[o] = Y(relu(acc)).
#pragma once

#include "emulator/arith.hpp"

namespace spill_hls::emu {

struct Dense {
    static constexpr const char* OP = "dense";
    int n_in = 0, n_out = 0;
    Activation activation = Activation::linear;
    Const weight, bias;  // bias null in ir.json: zeros of the weight's precision (the template's zeros)

    template <class Fields>
    static Dense read(const Fields& f) {
        Dense d;
        d.n_in = f.integer("n_in");
        d.n_out = f.integer("n_out");
        d.activation = read_activation(f, "activation");
        d.weight = f.constant("weight");
        if (!f.is_null("bias")) d.bias = f.constant("bias");
        return d;
    }

    void build(Built& L, const LayerHead& ly, const Net& net) const {
        const int n = net.size(ly.output);
        if (n_in != L.n_in || n_out != n) throw std::invalid_argument(ly.name + ": dense shapes");
        L.mac = Mac(weight, bias, ly.accum, net.format(ly.inputs[0]), n_out, n_in, L.c_acc, ly.name);
    }

    void run(const Built& L, const LayerHead& ly, int64_t* x, int64_t* out, const Tick& t) const {
        L.mac.run(x, t.acc, t.q, t.tmp);
        finish(L.mac, ly.accum, activation, t.acc, out, t.format(ly.output), ly.output, t.q);
    }
};

}  // namespace spill_hls::emu
