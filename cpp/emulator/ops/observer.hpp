// observer: runs kernels.h `observer` (IR.md section 4, `observer`): the harmonic observer's
// float32 tick, spill_observer.h's own code (one source: float sums are bit-exact only in one
// order), on one block of floats per spill. What the emulator adds is its own side of the
// boundary: s = e + 1 and the applied action rounded to float, the action cast into the output
// tensor by the fixed-point core; the misround switch mis-orders a float sum instead (mutation test).
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "emulator/arith.hpp"
#include "spill_observer.h"

namespace spill_hls::emu {

/// The observer's sizes and constants as the kernel reads them (c.name), at run time.
struct ObserverConsts {
    static constexpr int N_MAX = 66, K_MAX = 64, T_MAX = 34;  // 32 lines, 64 hypotheses, 32 compartments
    int cycles = 0, substeps = 0, latency = 0, nc = 0, nt = 0, nh = 0, nb = 0, n = 0;
    float w_if = 0, current_max = 0, plant_clip = 0, r_nom = 0, r_nom2 = 0, meas_noise = 0, gate = 0,
          release_var = 0, noise_scale = 0, noise_floor2 = 0, c0 = 0, span = 0, e_lo = 0, e_hi = 0,
          bias_gain = 0, nowcast = 0, tau = 0, dt_sub = 0, forget = 0, e0_mean = 0, half_cycle = 0,
          action_gain = 0;
    std::vector<float> w_cmd, ramp, tf, th, nu, omega, prior_var, q;
};

/// One spill's state: scalars and arrays in that spill's block of floats (zero after a reset).
struct ObserverView {
    float &k, &i_f, &i_f_end, &exits, &exit_var, &residual;
    float *pending, *tx, *tp, *x, *p, *loglik;

    static int size(const ObserverConsts& c) {
        return 6 + std::max(c.latency - 1, 1) + c.nt + c.nt * c.nt + c.nb * c.n + c.nb * c.n * c.n + c.nb;
    }
    ObserverView(float* b, const ObserverConsts& c)
        : k(b[0]), i_f(b[1]), i_f_end(b[2]), exits(b[3]), exit_var(b[4]), residual(b[5]) {
        pending = b + 6;
        tx = pending + std::max(c.latency - 1, 1);
        tp = tx + c.nt;
        x = tp + c.nt * c.nt;
        p = x + c.nb * c.n;
        loglik = p + c.nb * c.n * c.n;
    }
};

struct Observer {
    static constexpr const char* OP = "observer";
    int prev_action = -1;  // state tensor: the action word applied after the previous tick
    ObserverConsts c;

    template <class Fields>
    static float f32(const Fields& f, const char* k, double v) {
        if (!(std::isfinite(v) && double(float(v)) == v)) f.fail(k, "not a float32 value");
        return float(v);
    }
    template <class Fields>
    static float scalar(const Fields& f, const char* k) {
        return f32(f, k, f.number(k));
    }
    template <class Fields>
    static std::vector<float> array(const Fields& f, const char* k, size_t n) {
        const auto v = f.template as<std::vector<double>>(k);
        if (v.size() != n) f.fail(k, std::to_string(v.size()) + " values, expected " + std::to_string(n));
        std::vector<float> out;
        for (double d : v) out.push_back(f32(f, k, d));
        return out;
    }

    template <class Fields>
    static Observer read(const Fields& f) {
        Observer o;
        ObserverConsts& c = o.c;
        o.prev_action = f.tensor("prev_action");
        c.cycles = f.integer("cycles");
        c.substeps = f.integer("substeps");
        c.latency = f.integer("latency");
        c.nc = f.integer("compartments");
        c.nh = f.integer("lines");
        c.nb = f.integer("hypotheses");
        if (c.cycles < 1 || c.cycles > (1 << 20) || c.substeps < 1 || c.substeps > 1000)
            f.fail("cycles", "cycles in [1, 2^20] and substeps in [1, 1000]");
        if (c.latency < 1 || c.latency > 64) f.fail("latency", "outside [1, 64]");
        if (c.nc < 1 || c.nc + 2 > ObserverConsts::T_MAX) f.fail("compartments", "outside [1, 32]");
        if (c.nh < 1 || 2 * c.nh + 2 > ObserverConsts::N_MAX) f.fail("lines", "outside [1, 32]");
        if (c.nb < 1 || c.nb > ObserverConsts::K_MAX) f.fail("hypotheses", "outside [1, 64]");
        c.nt = c.nc + 2;
        c.n = 2 * c.nh + 2;
        const char* names[] = {"w_if",   "current_max", "plant_clip",  "r_nom",        "r_nom2", "meas_noise",
                               "gate",   "release_var", "noise_scale", "noise_floor2", "c0",     "span",
                               "e_lo",   "e_hi",        "bias_gain",   "nowcast",      "tau",    "dt_sub",
                               "forget", "e0_mean",     "half_cycle",  "action_gain"};
        float* dst[] = {&c.w_if,   &c.current_max, &c.plant_clip,  &c.r_nom,        &c.r_nom2, &c.meas_noise,
                        &c.gate,   &c.release_var, &c.noise_scale, &c.noise_floor2, &c.c0,     &c.span,
                        &c.e_lo,   &c.e_hi,        &c.bias_gain,   &c.nowcast,      &c.tau,    &c.dt_sub,
                        &c.forget, &c.e0_mean,     &c.half_cycle,  &c.action_gain};
        for (size_t i = 0; i < sizeof(names) / sizeof(names[0]); ++i) *dst[i] = scalar(f, names[i]);
        if (!(c.e_lo > 0 && c.e_lo <= c.e_hi && c.c0 > 0))
            f.fail("e_lo", "needs 0 < e_lo <= e_hi and c0 > 0");
        c.w_cmd = array(f, "w_cmd", size_t(c.substeps));
        c.ramp = array(f, "ramp", size_t(c.cycles) * size_t(c.substeps));
        c.tf = array(f, "tf", size_t(c.nt * c.nt));
        c.th = array(f, "th", size_t(c.nt));
        c.nu = array(f, "nu", size_t(c.nb * c.nh));
        c.omega = array(f, "omega", size_t(c.nb * c.nh));
        c.prior_var = array(f, "prior_var", size_t(c.n));
        c.q = array(f, "q", size_t(c.n));
        return o;
    }

    void build(Built& L, const LayerHead& ly, const Net& net) const {
        net.chk(prev_action, ly.name);
        if (L.n_in != 1 || net.size(ly.output) != 1 || net.size(prev_action) != 1)
            throw std::invalid_argument(ly.name + ": observer sizes");
        L.n_float = ObserverView::size(c);
    }

    void run(const Built&, const LayerHead& ly, int64_t* x, int64_t* out, const Tick& t) const {
        const Format& ef = t.format(ly.inputs[0]);
        const Format& af = t.format(prev_action);
        const float s = float(std::ldexp(double(x[0]), -ef.F()) + 1.0);
        const float applied = float(std::ldexp(double(t.at(prev_action)[0]), -af.F()));
        ObserverView v(t.fstate, c);
        const float a = t.q.misround
                            ? spill_obs::tick<ObserverConsts, ObserverView, true>(c, v, t.reset, s, applied)
                            : spill_obs::tick<ObserverConsts, ObserverView, false>(c, v, t.reset, s, applied);
        out[0] = int64_t(t.q.from_double(t.format(ly.output), double(a), ly.output));
    }
};

}  // namespace spill_hls::emu
