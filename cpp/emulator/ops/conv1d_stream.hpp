// conv1d_stream: mirrors kernels.h `conv1d_stream` (IR.md section 4, `conv1d_stream`). The line
// buffer (c_in rows of buffer_length samples, oldest first) shifts in the newest input; the newest
// output is a dense layer over the taps buffer[i][j * dilation], j = 0 .. kernel_size - 1.
#pragma once

#include "emulator/arith.hpp"

namespace spill_hls::emu {

struct Conv1dStream {
    static constexpr const char* OP = "conv1d_stream";
    int buffer = -1;  // a state tensor of c_in * buffer_length() words
    int c_in = 0, c_out = 0, kernel_size = 0, dilation = 1;
    Activation activation = Activation::linear;
    Const weight, bias;

    template <class Fields>
    static Conv1dStream read(const Fields& f) {
        Conv1dStream c;
        c.buffer = f.tensor("buffer");
        c.c_in = f.integer("c_in");
        c.c_out = f.integer("c_out");
        c.kernel_size = f.integer("kernel_size");
        c.dilation = f.integer("dilation");
        c.activation = read_activation(f, "activation");
        c.weight = f.constant("weight");
        c.bias = f.constant("bias");
        return c;
    }

    /// Samples a causal dilated kernel reads: the newest and (kernel_size - 1) * dilation before it
    /// (IR.md; spill_hls.ir.ops.conv1d_stream.buffer_length).
    int64_t buffer_length() const { return (int64_t(kernel_size) - 1) * dilation + 1; }

    void build(Built& L, const LayerHead& ly, const Net& net) const {
        net.chk(buffer, ly.name);
        if (c_in != L.n_in || c_out != net.size(ly.output) || kernel_size < 1 || dilation < 1 ||
            net.size(buffer) != int64_t(c_in) * buffer_length())
            throw std::invalid_argument(ly.name + ": conv shapes");
        L.mac = Mac(weight, bias, ly.accum, net.format(ly.inputs[0]), c_out, c_in * kernel_size, L.c_acc,
                    ly.name);
    }

    void run(const Built& L, const LayerHead& ly, int64_t* x, int64_t* out, const Tick& t) const {
        const int len = int(buffer_length());
        int64_t* buf = t.at(buffer);
        for (int i = 0; i < c_in; ++i) {
            int64_t* bi = buf + size_t(i) * len;
            std::copy(bi + 1, bi + len, bi);
            bi[len - 1] = x[i];
        }
        int64_t* taps = x + c_in;
        for (int i = 0; i < c_in; ++i)
            for (int j = 0; j < kernel_size; ++j)
                taps[i * kernel_size + j] = buf[size_t(i) * len + size_t(j) * dilation];
        L.mac.run(taps, t.acc, t.q, t.tmp);
        finish(L.mac, ly.accum, activation, t.acc, out, t.format(ly.output), ly.output, t.q);
    }
};

}  // namespace spill_hls::emu
