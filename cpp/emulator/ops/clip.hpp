// clip: mirrors kernels.h `clip` (IR.md section 4, `clip`). For each i, compared exactly:
// y[i] = Y(hi) if x[i] > hi, Y(lo) if x[i] < lo, else Y(x[i]); lo, hi = bounds, Y's values.
#pragma once

#include "emulator/arith.hpp"

namespace spill_hls::emu {

struct Clip {
    static constexpr const char* OP = "clip";
    int n_in = 0;
    Const bounds;  // (lo, hi), in the result's precision

    template <class Fields>
    static Clip read(const Fields& f) {
        Clip c;
        c.n_in = f.integer("n_in");
        c.bounds = f.constant("bounds");
        return c;
    }

    void build(Built& L, const LayerHead& ly, const Net& net) const {
        if (n_in != L.n_in || n_in != net.size(ly.output))
            throw std::invalid_argument(ly.name + ": clip sizes");
        if (bounds.raw.size() != 2) throw std::invalid_argument(ly.name + ": clip bounds");
    }

    void run(const Built&, const LayerHead& ly, int64_t* x, int64_t* out, const Tick& t) const {
        const int Fx = t.format(ly.inputs[0]).F();
        const Format& yf = t.format(ly.output);
        const Val lo{bounds.raw[0], bounds.precision.F()}, hi{bounds.raw[1], bounds.precision.F()};
        for (int i = 0; i < n_in; ++i) {
            const Val v{x[i], Fx};
            const Val& c = cmp(v, hi) > 0 ? hi : (cmp(v, lo) < 0 ? lo : v);
            out[i] = int64_t(t.q(yf, c, ly.output));
        }
    }
};

}  // namespace spill_hls::emu
