// pid: mirrors kernels.h `pid` (IR.md section 4, `pid`): a clamped integrator with anti-windup
// against the output bound; u = -(gp e + gi integral + gd (e - prev_error)).
#pragma once

#include "emulator/arith.hpp"

namespace spill_hls::emu {

struct Pid {
    static constexpr const char* OP = "pid";
    int integral = -1, prev_error = -1;  // state tensors (1 word each)
    Const gains, integral_limit;         // (gp, gi, gd); (limit,) in the integrator's precision

    template <class Fields>
    static Pid read(const Fields& f) {
        Pid p;
        p.integral = f.tensor("integral");
        p.prev_error = f.tensor("prev_error");
        p.gains = f.constant("gains");
        p.integral_limit = f.constant("integral_limit");
        return p;
    }

    void build(Built&, const LayerHead& ly, const Net& net) const {
        net.chk(integral, ly.name);
        net.chk(prev_error, ly.name);
        if (gains.raw.size() != 3 || integral_limit.raw.size() != 1)
            throw std::invalid_argument(ly.name + ": gains / integral_limit");
    }

    void run(const Built& L, const LayerHead& ly, int64_t*, int64_t* out, const Tick& t) const {
        const Quantiser& q = t.q;
        const Format& ef = t.format(ly.inputs[0]);
        const Format& sf = t.format(integral);
        const Format& pf = t.format(prev_error);
        const Format& yf = t.format(ly.output);
        const Format& gf = gains.precision;
        const Format& af = ly.accum;
        const Val e{t.at(ly.inputs[0])[0], ef.F()};
        int64_t& I_raw = t.at(integral)[0];
        int64_t& prev = t.at(prev_error)[0];
        const Val I{I_raw, sf.F()};
        const Val lim{integral_limit.raw[0], integral_limit.precision.F()};
        const Val sum = add(I, e);
        i128 cand;
        if (cmp(sum, lim) > 0) cand = q(sf, lim, integral);
        else if (cmp(sum, neg(lim)) < 0) cand = q(sf, neg(lim), integral);
        else cand = q(sf, sum, integral);
        const int c_acc = L.c_acc;
        i128 acc = q(af, mul(Val{gains.raw[0], gf.F()}, e), c_acc);
        acc = q(af, add(Val{acc, af.F()}, mul(Val{gains.raw[1], gf.F()}, Val{cand, sf.F()})), c_acc);
        acc = q(af, add(Val{acc, af.F()}, mul(Val{gains.raw[2], gf.F()}, sub(e, Val{prev, pf.F()}))), c_acc);
        const i128 u = q(yf, neg(Val{acc, af.F()}), ly.output);
        // the bound, ACTION_BOUND (output format) as the layer's result type
        const i128 bnd = q(yf, Val{t.output.bound_raw, t.output.precision.F()}, -1);
        const Val U{u, yf.F()}, Bd{bnd, yf.F()};
        if (!(cmp(U, Bd) > 0 || cmp(U, neg(Bd)) < 0)) I_raw = int64_t(cand);
        prev = int64_t(q(pf, e, -1));
        out[0] = int64_t(u);
    }
};

}  // namespace spill_hls::emu
