// spill-hls kernels: the arithmetic of each IR layer op, as C++ templates over config structs
// (parameters.h). Every expression is evaluated in full precision, as ap_fixed does, and rounds
// only where it is assigned to a typed variable; the IR documents the same sequence
// (python/spill_hls/convert/IR.md), so the emulator computes the same bits. C++14, no dynamic
// memory, loops with constant bounds.
//
// Each kernel states its schedule for both backends (spill_pragmas.h, the backend's own):
// SPILL_PRAGMA(HLS ...) lines for Vitis HLS, SPILL_UNROLL_ALL on a loop that runs at once, and
// SPILL_UNROLL(CFG::...) on a loop, its unroll factor, set per layer in parameters.h by the backend
// (python/spill_hls/hls/backends/<name>), so that what the estimator costs is what the code asks the HLS
// compiler to build.
//
// The fixed-point types are ap_fixed (Vitis) or ac_fixed (oneAPI): the project's spill_types.h
// holds the little that differs. Constants (weights, biases, tables, PID gains) are arrays of raw
// words (weights.h): a C integer per value in the C simulation (spill_types.h), reinterpreted as
// their fixed type where they are read (word<T>). Plain integer arrays are static data, so a big
// weights.h compiles in a fraction of a second with any ap_types headers; an array of ap_fixed
// initialised from doubles costs one dynamic constructor per value (minutes with the vendor's).
#ifndef SPILL_KERNELS_H
#define SPILL_KERNELS_H

#include "spill_pragmas.h"  // the backend's: SPILL_PRAGMA (Vitis HLS) and SPILL_UNROLL (both)
#include "spill_types.h"
#include "spill_observer.h"  // after the pragmas: its row loops take SPILL_UNROLL

namespace spill {

// Table lookup: index = raw bits of index_t(x + range), an unsigned saturating type whose LSB is
// the table step: it rounds (or truncates) and clamps to [0, size - 1] by itself.
template <class TCFG, class in_t>
typename TCFG::value_t lookup(const in_t& x, const typename TCFG::raw_t table[TCFG::size]) {
    SPILL_PRAGMA(HLS INLINE)
    typename TCFG::index_t i = x + typename TCFG::range_t(TCFG::range);
    return word<typename TCFG::value_t>(table[low_bits<TCFG::index_bits>(i)]);
}

// Dense: y[o] = act(acc), acc = bias[o] + sum_j w[o][j] * x[j], accumulated in order j = 0, 1, ...
template <class CFG, class x_t, class y_t>
void dense(const x_t x[CFG::n_in], y_t y[CFG::n_out],
           const typename CFG::weight_raw_t w[CFG::n_out * CFG::n_in],
           const typename CFG::bias_raw_t b[CFG::n_out]) {
    typedef typename CFG::weight_t weight_t;
    typedef typename CFG::bias_t bias_t;
    SPILL_PRAGMA(HLS PIPELINE II = CFG::reuse_factor)
    SPILL_PRAGMA(HLS ARRAY_PARTITION variable = w cyclic factor = CFG::multipliers)
    SPILL_PRAGMA(HLS ALLOCATION operation instances = mul limit = CFG::multipliers)
    SPILL_UNROLL(CFG::unroll_out)
    for (int o = 0; o < CFG::n_out; o++) {
        typename CFG::accum_t acc = word<bias_t>(b[o]);
        SPILL_UNROLL(CFG::unroll_in)
        for (int j = 0; j < CFG::n_in; j++) acc = acc + word<weight_t>(w[o * CFG::n_in + j]) * x[j];
        if (CFG::relu && acc < 0) acc = 0;
        y[o] = acc;
    }
}

// GRU cell, PyTorch gate order (r, z, n) and reset-after:
//   r = sigmoid(W_ir x + b_ir + W_hr h + b_hr), z likewise,
//   n = tanh(W_in x + b_in + r * (W_hn h + b_hn)), h' = n + z * (h - n)  (= (1 - z) n + z h).
template <class CFG, class x_t>
void gru(const x_t x[CFG::n_in], typename CFG::state_t h[CFG::n_hid],
         const typename CFG::weight_raw_t w_ih[3 * CFG::n_hid * CFG::n_in],
         const typename CFG::weight_raw_t w_hh[3 * CFG::n_hid * CFG::n_hid],
         const typename CFG::bias_raw_t b_ih[3 * CFG::n_hid],
         const typename CFG::bias_raw_t b_hh[3 * CFG::n_hid],
         const typename CFG::sigmoid_cfg::raw_t sigmoid_table[CFG::sigmoid_cfg::size],
         const typename CFG::tanh_cfg::raw_t tanh_table[CFG::tanh_cfg::size]) {
    SPILL_PRAGMA(HLS PIPELINE II = CFG::reuse_factor)
    SPILL_PRAGMA(HLS ARRAY_PARTITION variable = w_ih cyclic factor = CFG::multipliers_ih)
    SPILL_PRAGMA(HLS ARRAY_PARTITION variable = w_hh cyclic factor = CFG::multipliers_hh)
    typedef typename CFG::accum_t accum_t;
    typedef typename CFG::weight_t weight_t;
    typedef typename CFG::bias_t bias_t;
    accum_t ax[3 * CFG::n_hid], ah[3 * CFG::n_hid];
    SPILL_UNROLL(CFG::unroll_gate)
    for (int g = 0; g < 3 * CFG::n_hid; g++) {
        accum_t a = word<bias_t>(b_ih[g]);
        SPILL_UNROLL(CFG::unroll_ih)
        for (int j = 0; j < CFG::n_in; j++) a = a + word<weight_t>(w_ih[g * CFG::n_in + j]) * x[j];
        accum_t c = word<bias_t>(b_hh[g]);
        SPILL_UNROLL(CFG::unroll_hh)
        for (int j = 0; j < CFG::n_hid; j++) c = c + word<weight_t>(w_hh[g * CFG::n_hid + j]) * h[j];
        ax[g] = a;
        ah[g] = c;
    }
    typename CFG::table_t r[CFG::n_hid], z[CFG::n_hid], n[CFG::n_hid];
    SPILL_UNROLL_ALL  // the gates of every unit at once, as the estimate costs them
        for (int i = 0; i < CFG::n_hid; i++) {
        typename CFG::act_t pr = ax[i] + ah[i];
        typename CFG::act_t pz = ax[CFG::n_hid + i] + ah[CFG::n_hid + i];
        r[i] = lookup<typename CFG::sigmoid_cfg>(pr, sigmoid_table);
        z[i] = lookup<typename CFG::sigmoid_cfg>(pz, sigmoid_table);
        typename CFG::act_t pn = ax[2 * CFG::n_hid + i] + r[i] * ah[2 * CFG::n_hid + i];
        n[i] = lookup<typename CFG::tanh_cfg>(pn, tanh_table);
    }
    SPILL_UNROLL_ALL
    for (int i = 0; i < CFG::n_hid; i++) h[i] = n[i] + z[i] * (h[i] - n[i]);
}

// Causal dilated Conv1d, streaming: shift the newest input into the line buffer (oldest first,
// buf_len = (k - 1) * dilation + 1 per input channel) and compute only the newest output:
// y[o] = act(b[o] + sum_i sum_j w[o][i][j] * buf[i][j * dilation]), in order i, then j.
template <class CFG, class x_t, class y_t>
void conv1d_stream(const x_t x[CFG::c_in], x_t buf[CFG::c_in * CFG::buf_len], y_t y[CFG::c_out],
                   const typename CFG::weight_raw_t w[CFG::c_out * CFG::c_in * CFG::kernel],
                   const typename CFG::bias_raw_t b[CFG::c_out]) {
    typedef typename CFG::weight_t weight_t;
    typedef typename CFG::bias_t bias_t;
    SPILL_PRAGMA(HLS PIPELINE II = CFG::reuse_factor)
    SPILL_PRAGMA(HLS ARRAY_PARTITION variable = w cyclic factor = CFG::multipliers)
    SPILL_PRAGMA(HLS ARRAY_PARTITION variable = buf complete)
    SPILL_PRAGMA(HLS ALLOCATION operation instances = mul limit = CFG::multipliers)
    SPILL_UNROLL_ALL  // the line buffer shifts at once: registers (complete partition)
        for (int i = 0; i < CFG::c_in; i++) {
        SPILL_UNROLL_ALL
        for (int t = 0; t < CFG::buf_len - 1; t++) buf[i * CFG::buf_len + t] = buf[i * CFG::buf_len + t + 1];
        buf[i * CFG::buf_len + CFG::buf_len - 1] = x[i];
    }
    SPILL_UNROLL(CFG::unroll_out)
    for (int o = 0; o < CFG::c_out; o++) {
        typename CFG::accum_t acc = word<bias_t>(b[o]);
        SPILL_UNROLL(CFG::unroll_in)
        for (int i = 0; i < CFG::c_in; i++) {
            SPILL_UNROLL(CFG::unroll_tap)
            for (int j = 0; j < CFG::kernel; j++)
                acc = acc + word<weight_t>(w[(o * CFG::c_in + i) * CFG::kernel + j]) *
                                buf[i * CFG::buf_len + j * CFG::dilation];
        }
        if (CFG::relu && acc < 0) acc = 0;
        y[o] = acc;
    }
}

// PID with a clamped integrator and anti-windup (controllers/pid.py):
//   candidate = state(clamp(integral + e, -L, L)),
//   u = -(gp e + gi candidate + gd (e - prev_e)), accumulated in that order,
//   the integrator takes the candidate only while u lies within [-bound, bound].
template <class CFG, class e_t, class y_t>
void pid(const e_t e[1], y_t y[1], typename CFG::state_t integral[1], e_t prev_e[1],
         const typename CFG::weight_raw_t gains_raw[3], const typename CFG::state_raw_t limit_raw[1],
         const y_t& bound) {
    SPILL_PRAGMA(HLS PIPELINE II = CFG::reuse_factor)
    typedef typename CFG::weight_t weight_t;
    typedef typename CFG::state_t state_t;
    const weight_t gp = word<weight_t>(gains_raw[0]), gi = word<weight_t>(gains_raw[1]),
                   gd = word<weight_t>(gains_raw[2]);
    const state_t limit = word<state_t>(limit_raw[0]);
    state_t candidate;
    if (integral[0] + e[0] > limit) candidate = limit;
    else if (integral[0] + e[0] < -limit) candidate = -limit;
    else candidate = integral[0] + e[0];
    typename CFG::accum_t acc = gp * e[0];
    acc = acc + gi * candidate;
    acc = acc + gd * (e[0] - prev_e[0]);
    y_t u = -acc;
    if (!(u > bound || u < -bound)) integral[0] = candidate;
    prev_e[0] = e[0];
    y[0] = u;
}

// Clip: y[i] = clamp(x[i], lo, hi), compared exactly, then cast to y_t (the bounds are y_t values).
template <class CFG, class x_t, class y_t>
void clip(const x_t x[CFG::n_in], y_t y[CFG::n_in], const typename CFG::bound_raw_t bounds[2]) {
    SPILL_PRAGMA(HLS PIPELINE II = CFG::reuse_factor)
    typedef typename CFG::bound_t bound_t;
    const bound_t lo = word<bound_t>(bounds[0]), hi = word<bound_t>(bounds[1]);
    SPILL_UNROLL_ALL
    for (int i = 0; i < CFG::n_in; i++) {
        if (x[i] > hi) y[i] = hi;
        else if (x[i] < lo) y[i] = lo;
        else y[i] = x[i];
    }
}

// Harmonic observer (controllers/observer.py): its float32 tick is spill_observer.h's, on the
// state of one spill (the controller's: a static of the Vitis top, a member of the oneAPI class)
// and the run-time constants `c` (the top's `constants` argument: sizes static, values written
// by the host between spills);
// s = e + 1 and the applied action come in as doubles rounded to float, the action goes out as
// y_t(double(a)) (exact, then y_t's own rounding and overflow). Its float multiply-add lanes:
// the unroll factor of spill_observer.h's row loops, and (Vitis) at most that many float
// multipliers and adders over the whole tick, inlined into this function.
template <class CFG, class e_t, class a_t, class y_t>
void observer(const e_t e[1], const a_t applied[1], bool reset, y_t y[1], spill_obs::State<CFG>& state,
              const CFG& c) {
    SPILL_PRAGMA(HLS INLINE recursive)
    SPILL_PRAGMA(HLS ALLOCATION operation instances = fmul limit = CFG::lanes)
    SPILL_PRAGMA(HLS ALLOCATION operation instances = fadd limit = CFG::lanes)
    const float s = float(e[0].to_double() + 1.0);
    const float a = spill_obs::tick(c, state, reset, s, float(applied[0].to_double()));
    y[0] = y_t(double(a));
}

// Output stage: clamp to [-bound, bound] (the action limit and the 80 A rail), saturating.
template <class out_t, class y_t>
out_t limit_action(const y_t& y, const out_t& bound) {
    SPILL_PRAGMA(HLS INLINE)
    out_t a;
    if (y > bound) a = bound;
    else if (y < -bound) a = -bound;
    else a = y;
    return a;
}

}  // namespace spill

#endif
