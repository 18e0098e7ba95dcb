// The harmonic observer's tick in IEEE float32 (controllers/observer.py; IR.md section 4,
// `observer`): one source for the generated project and the emulator, because float results are
// bit-exact only under one order of operations. Every operation is a float +, -, *, / or sqrt
// (correctly rounded in C++ and in the HLS floating-point operators), an exact scaling by a power
// of two (ldexp, frexp) or a comparison: exp, log, sin, cos and log Phi are written here from them,
// never taken from a maths library (glibc's and the HLS tools' differ in the last bits). Compile
// with -ffp-contract=off: a fused multiply-add rounds once where this code rounds twice.
//
// Every function is total: NaN, infinite or out-of-range inputs give a defined, finite value, and
// every float-to-int conversion sees an integer in range (a NaN converted to int is undefined
// behaviour, and an HLS operator need not agree with x86 on it). The filter keeps its covariances
// positive definite the way float32 allows (the variance ratio of a censored update in [0, 1],
// innovation variances floored at their measurement noise, no negative variance on a diagonal),
// and the bank returns to its prior if its state is nevertheless not finite. On ordinary spills the
// guards change nothing; they act in beam gaps, on floor samples and on a spill with no beam.
//
// `C` holds the sizes and constants (the generated project's constants struct: static sizes,
// the values written at run time; or the emulator's run-time one), `S` the state of one spill
// (the kernel's static struct, or a view into the emulator's per-spill block); both are read as
// c.name / s.name. The latency is a run-time value up to the queue's depth (C::latency_max).
#ifndef SPILL_OBSERVER_H
#define SPILL_OBSERVER_H

#include <cmath>

// The row loops' unroll (the float lanes, C::lanes): a project's spill_pragmas.h, included first,
// sets it for its HLS compiler; the emulator has no schedule.
#ifndef SPILL_UNROLL
#define SPILL_UNROLL(n)
#endif

namespace spill_obs {

static const float FLOAT_MAX = 3.40282347e+38f, FLOAT_MIN_NORMAL = 1.17549435e-38f;

//! True for a finite float (false for NaN and +-inf), by comparisons alone.
inline bool finite_f(float x) { return x >= -FLOAT_MAX && x <= FLOAT_MAX; }

//! Nearest integer, ties to even, for |x| < 2^22 (the 1.5 * 2^23 shift of IEEE rounding).
inline float rint_f(float x) {
    const float shift = 12582912.0f;
    return (x + shift) - shift;
}

//! exp(x): x = k ln2 + r, |r| <= ln2 / 2 (ln2 in two parts, the first exact times k), Taylor to r^7.
//! NaN and x < -87 give 0, x > 88 exp(88): int(k) sees an integer in [-126, 127].
inline float exp_f(float x) {
    if (!(x >= -87.0f)) return 0.0f;
    if (x > 88.0f) x = 88.0f;
    const float k = rint_f(x * 1.44269504f);
    const float r = (x - k * 0.693145752f) - k * 1.42860677e-6f;
    float p = 1.98412698e-4f;
    p = p * r + 1.38888889e-3f;
    p = p * r + 8.33333333e-3f;
    p = p * r + 4.16666667e-2f;
    p = p * r + 1.66666667e-1f;
    p = p * r + 0.5f;
    p = p * r + 1.0f;
    p = p * r + 1.0f;
    return std::ldexp(p, int(k));
}

//! log(x): x = m 2^e with m in [sqrt(1/2), sqrt(2)), log m = 2 atanh(f / (2 + f)); x is taken
//! into [smallest normal, largest finite] first (NaN, 0 and negatives to the smallest normal).
inline float log_f(float x) {
    if (!(x >= FLOAT_MIN_NORMAL)) x = FLOAT_MIN_NORMAL;
    if (x > FLOAT_MAX) x = FLOAT_MAX;
    int e = 0;
    float m = std::frexp(x, &e);
    if (m < 0.707106781f) {
        m = m + m;
        e = e - 1;
    }
    const float f = m - 1.0f;
    const float s = f / (2.0f + f);
    const float z = s * s;
    float p = 1.11111111e-1f;
    p = p * z + 1.42857143e-1f;
    p = p * z + 2.0e-1f;
    p = p * z + 3.33333333e-1f;
    const float ls = 2.0f * s + 2.0f * s * (z * p);
    const float ef = float(e);
    return ef * 0.693145752f + (ls + ef * 1.42860677e-6f);
}

//! sin and cos of 2 pi `turns` (|turns| <= 2^22; NaN and beyond give those of 0): exact reduction
//! to |u| <= 1/8 turn, Taylor series.
inline void sincos_turns(float turns, float* sin_out, float* cos_out) {
    if (!(turns >= -4194304.0f && turns <= 4194304.0f)) turns = 0.0f;
    const float r = turns - rint_f(turns);
    const float qf = rint_f(r * 4.0f);
    const float u = r - qf * 0.25f;
    const float a = u * 6.28318531f;
    const float a2 = a * a;
    float ps = 2.75573192e-6f;
    ps = ps * a2 - 1.98412698e-4f;
    ps = ps * a2 + 8.33333333e-3f;
    ps = ps * a2 - 1.66666667e-1f;
    const float sa = a + a * (a2 * ps);
    float pc = -2.75573192e-7f;
    pc = pc * a2 + 2.48015873e-5f;
    pc = pc * a2 - 1.38888889e-3f;
    pc = pc * a2 + 4.16666667e-2f;
    pc = pc * a2 - 0.5f;
    const float ca = 1.0f + a2 * pc;
    const int q = int(qf) & 3;
    if (q == 0) {
        *sin_out = sa;
        *cos_out = ca;
    } else if (q == 1) {
        *sin_out = ca;
        *cos_out = -sa;
    } else if (q == 2) {
        *sin_out = -sa;
        *cos_out = -ca;
    } else {
        *sin_out = -ca;
        *cos_out = sa;
    }
}

//! log Phi(b), Phi the standard normal CDF: Phi(b) = erfc(z) / 2 with z = -b / sqrt(2), and
//! erfc(|z|) = t exp(-z^2 + P(t)), t = 1 / (1 + |z| / 2) (the Chebyshev fit of Numerical Recipes'
//! erfcc, relative error < 1.2e-7), taken in the log domain so that no tail underflows. b is taken
//! into [-BETA_MAX, BETA_MAX] first (NaN to -BETA_MAX), where the result is finite.
static const float BETA_MAX = 1.0e4f;
inline float log_ndtr_f(float b) {
    if (!(b >= -BETA_MAX)) b = -BETA_MAX;
    if (b > BETA_MAX) b = BETA_MAX;
    const float z = -b * 0.707106781f;
    const float az = z < 0.0f ? -z : z;
    const float t = 1.0f / (1.0f + 0.5f * az);
    float p = 0.17087277f;
    p = p * t - 0.82215223f;
    p = p * t + 1.48851587f;
    p = p * t - 1.13520398f;
    p = p * t + 0.27886807f;
    p = p * t - 0.18628806f;
    p = p * t + 0.09678418f;
    p = p * t + 0.37409196f;
    p = p * t + 1.00002368f;
    p = p * t - 1.26551223f;
    const float l = p - az * az;  // log(erfc(|z|) / t)
    if (z >= 0.0f) return (log_f(t) + l) - 0.693147181f;
    return log_f(1.0f - 0.5f * (t * exp_f(l)));
}

static const float LOG_SQRT_2PI = 0.918938533f;

//! The posterior of a censored measurement, h ~ N(pred, sd^2) observed only as h <= 0, beta =
//! -pred / sd, log_cdf = log Phi(beta): its mean minus pred (`shift`) and its variance over sd^2
//! (`keep` = 1 - lam (lam + beta), lam = phi(beta) / Phi(beta); exactly in (0, 1)). Below beta = -6
//! (u = -beta) both come from the asymptotic series in w = 1 / u^2, lam = u + (1 - 2w + 10w^2 -
//! 74w^3 + 706w^4) / u and keep = w (1 - 6w + 50w^2 - 518w^3 + 6354w^4) (relative error < 1.2e-3 at
//! u = 6, < 1e-4 from u = 8): the direct form cancels there in float32 (keep's error grows as
//! 3e-8 u^4; negative from u ~ 20 in a beam gap, which made P indefinite and the filter NaN).
inline void censored_posterior(float pred, float sd, float beta, float log_cdf, float* shift, float* keep) {
    float kp;
    if (beta < -6.0f) {
        const float u = -beta;
        const float w = 1.0f / (u * u);
        const float lam_minus_u = (1.0f + w * (-2.0f + w * (10.0f + w * (-74.0f + w * 706.0f)))) / u;
        *shift = -pred - sd * lam_minus_u;  // -sd lam, with sd u = pred taken exactly
        kp = w * (1.0f + w * (-6.0f + w * (50.0f + w * (-518.0f + w * 6354.0f))));
    } else {
        const float lam = exp_f(((-0.5f * beta) * beta - LOG_SQRT_2PI) - log_cdf);
        *shift = -sd * lam;
        kp = 1.0f - lam * (lam + beta);
    }
    if (!(kp >= 0.0f)) kp = 0.0f;  // the variance ratio's own range, [0, 1]
    if (kp > 1.0f) kp = 1.0f;
    *keep = kp;
}

//! The screened control current's replay of one cycle (SpillModel.actuate): the action through the
//! plant's clip and latency, cmd_j = clamp(ramp + a, 0, I_max), I_f <- w_if I_f + sum_j w_cmd_j cmd_j.
template <class C, class S>
void actuate(const C& c, S& s, int cycle, float a) {
    if (c.plant_clip > 0.0f) {
        if (a > c.plant_clip) a = c.plant_clip;
        else if (a < -c.plant_clip) a = -c.plant_clip;
    }
    if (c.latency > 1) {  // a shift register of the latency - 1 actions still on their way
        const float out = s.pending[0];
        for (int i = 0; i + 1 < c.latency - 1; i++) s.pending[i] = s.pending[i + 1];
        s.pending[c.latency - 2] = a;
        a = out;
    }
    float i_f = c.w_if * s.i_f;
    for (int j = 0; j < c.substeps; j++) {
        float cmd = c.ramp[cycle * c.substeps + j] + a;
        if (cmd < 0.0f) cmd = 0.0f;
        else if (cmd > c.current_max) cmd = c.current_max;
        i_f = i_f + c.w_cmd[j] * cmd;
    }
    s.i_f = i_f;
}

//! cos (phi[0..H)) and sin (phi[H..2H)) of hypothesis k's lines at time t (s).
template <class C>
void features(const C& c, int k, float t, float* phi) {
    for (int h = 0; h < c.nh; h++) {
        float sn = 0.0f, cs = 0.0f;
        sincos_turns(c.nu[k * c.nh + h] * t, &sn, &cs);
        phi[h] = cs;
        phi[c.nh + h] = sn;
    }
}

//! The time (s) of the middle of sub-step `pos` (counted from the spill's start).
template <class C>
float substep_time(const C& c, float pos) {
    return (pos + 0.5f) * c.dt_sub;
}

//! Every hypothesis of the bank at its prior, with equal weights (a new spill, or a state gone
//! non-finite).
template <class C, class S>
void reset_bank(const C& c, S& s) {
    for (int k = 0; k < c.nb; k++) {
        s.loglik[k] = 0.0f;
        for (int i = 0; i < c.n; i++) s.x[k * c.n + i] = i == c.n - 1 ? c.e0_mean : 0.0f;
        for (int i = 0; i < c.n; i++)
            for (int j = 0; j < c.n; j++) s.p[(k * c.n + i) * c.n + j] = i == j ? c.prior_var[i] : 0.0f;
    }
}

//! Set the state of a new spill (reset): no action yet, the priors of both filters.
template <class C, class S>
void initial_state(const C& c, S& s) {
    s.k = 0.0f;
    s.i_f = 0.0f;
    s.i_f_end = 0.0f;
    s.exits = 0.0f;
    s.exit_var = 0.0f;
    s.residual = 0.0f;
    for (int i = 0; i < c.latency - 1; i++) s.pending[i] = 0.0f;
    for (int i = 0; i < c.nt; i++) s.tx[i] = i == c.nc ? 1.0f : 0.0f;
    for (int i = 0; i < c.nt * c.nt; i++) s.tp[i] = i == c.nc * c.nt + c.nc ? c.release_var : 0.0f;
    reset_bank(c, s);
}

//! The separatrix position x = sqrt(-log E / c0) of the beam fraction E outside it (E clamped into
//! [e_lo, e_hi], NaN to e_lo; the root's argument is >= 0).
template <class C>
float separatrix(const C& c, float e) {
    if (!(e >= c.e_lo)) e = c.e_lo;
    else if (e > c.e_hi) e = c.e_hi;
    float arg = -log_f(e) / c.c0;
    if (!(arg >= 0.0f)) arg = 0.0f;
    return std::sqrt(arg);
}

//! One EKF step of every hypothesis on the separatrix at the end of cycle j (released beam y,
//! its variance y_var): an equality while extracting, a censored (h <= 0) measurement in a gap.
//! P stays exactly symmetric (ph_i ph_m and ph_m ph_i are the same float product); the guards keep
//! it positive definite as far as float32 allows, and a bank whose state is not finite is reset.
template <class C, class S, bool MISORDER>
void update_bank(const C& c, S& s, int j, float y, float y_var, bool extracting) {
    const int n = c.n, nh2 = 2 * c.nh;
    const float t = substep_time(c, float(j * c.substeps + c.substeps - 1));
    if (!(y_var >= 0.0f)) y_var = 0.0f;
    bool finite = true;
    for (int k = 0; k < c.nb; k++) {
        float* x = &s.x[k * n];
        float* p = &s.p[k * n * n];
        float hv[C::N_MAX], ph[C::N_MAX];
        features(c, k, t, hv);
        float big_e = x[n - 1] + y;
        if (!(big_e >= c.e_lo)) big_e = c.e_lo;
        else if (big_e > c.e_hi) big_e = c.e_hi;
        float xs = separatrix(c, big_e);
        if (!(xs >= 1.0e-3f)) xs = 1.0e-3f;
        const float dx = -1.0f / (2.0f * c.c0 * big_e * xs);
        float pred = 0.0f;
        if (MISORDER) {  // the mutation test's deliberately mis-ordered sum (emulator only)
            for (int i = nh2 - 1; i >= 0; i--) pred = pred + x[i] * hv[i];
        } else {
            for (int i = 0; i < nh2; i++) pred = pred + x[i] * hv[i];
        }
        pred = pred + x[nh2] + c.span * ((xs + s.i_f_end) - 1.0f);
        hv[nh2] = 1.0f;
        hv[nh2 + 1] = c.span * dx;
        for (int i = 0; i < n; i++) {
            float acc = 0.0f;
            SPILL_UNROLL(C::lanes)
            for (int m = 0; m < n; m++) acc = acc + p[i * n + m] * hv[m];
            ph[i] = acc;
        }
        const float sdx = c.span * dx;
        const float r = c.noise_scale * (sdx * sdx) * y_var + c.noise_floor2;
        float var = 0.0f;
        for (int i = 0; i < n; i++) var = var + ph[i] * hv[i];
        var = var + r;
        if (!(var >= r)) var = r;  // h P h >= 0: below the measurement noise only if P is not PD
        if (!(var >= 1.0e-30f)) var = 1.0e-30f;
        const float sd = std::sqrt(var);
        float beta = -pred / sd;
        if (!(beta >= -BETA_MAX)) beta = -BETA_MAX;
        if (beta > BETA_MAX) beta = BETA_MAX;
        float shift, keep, ll;
        if (extracting) {
            shift = -pred;
            keep = 0.0f;
            ll = ((-0.5f * beta) * beta - log_f(sd)) - LOG_SQRT_2PI;
        } else {
            const float log_cdf = log_ndtr_f(beta);
            censored_posterior(pred, sd, beta, log_cdf, &shift, &keep);
            ll = log_cdf;
        }
        const float g = shift / var;
        for (int i = 0; i < n; i++) {
            x[i] = x[i] + ph[i] * g;
            finite &= finite_f(x[i]);
        }
        const float f = (1.0f - keep) / var;
        for (int i = 0; i < n; i++) {
            SPILL_UNROLL(C::lanes)
            for (int m = 0; m < n; m++) {
                p[i * n + m] = p[i * n + m] - (ph[i] * ph[m]) * f;
                finite &= finite_f(p[i * n + m]);
            }
        }
        for (int i = 0; i < n; i++) {  // no variance below zero (a NaN stays, for the reset)
            float d = p[i * n + i];
            if (d < 0.0f) d = 0.0f;
            p[i * n + i] = d + c.q[i];
        }
        s.loglik[k] = c.forget * s.loglik[k] + ll;
        finite &= finite_f(s.loglik[k]);
    }
    if (!finite) reset_bank(c, s);
}

//! The posterior weight of every hypothesis: the softmax of the log-likelihoods.
template <class C, class S>
void weights(const C& c, const S& s, float* w) {
    float top = s.loglik[0];
    for (int k = 1; k < c.nb; k++)
        if (s.loglik[k] > top) top = s.loglik[k];
    float sum = 0.0f;
    for (int k = 0; k < c.nb; k++) {
        w[k] = exp_f(s.loglik[k] - top);
        sum = sum + w[k];
    }
    for (int k = 0; k < c.nb; k++) w[k] = w[k] / sum;
}

//! Measured minus predicted disturbance current (A) at the end of cycle j, mixed over the bank.
template <class C, class S>
float residual_at(const C& c, const S& s, int j, float y, const float* w) {
    const int n = c.n, nh2 = 2 * c.nh;
    const float t = substep_time(c, float(j * c.substeps + c.substeps - 1));
    float out = 0.0f;
    for (int k = 0; k < c.nb; k++) {
        const float* x = &s.x[k * n];
        float phi[C::N_MAX];
        features(c, k, t, phi);
        const float xs = separatrix(c, x[n - 1] + y);
        const float measured = c.span * ((1.0f - xs) - s.i_f);
        float predicted = 0.0f;
        for (int i = 0; i < nh2; i++) predicted = predicted + x[i] * phi[i];
        predicted = predicted + x[nh2];
        out = out + w[k] * (measured - predicted);
    }
    return out;
}

//! One tick: the newest sample `sample` (s_k) and the action applied after the previous one
//! (`applied`, ignored on the first tick) in; the observer's action (A) out.
template <class C, class S, bool MISORDER = false>
float tick(const C& c, S& s, bool reset, float sample, float applied) {
    if (reset) initial_state(c, s);
    // a tick count int() takes, small enough that (k + latency) * substeps stays an int (ticks past
    // 2^21 repeat the last)
    if (!(s.k >= 0.0f && s.k <= 2097152.0f)) s.k = 2097152.0f;
    const int k = int(s.k);
    const int nc = c.nc, nt = c.nt;
    // 1. the commanded-current path: cycle 0 runs on no action, cycle k on the previous action
    if (k == 0) {
        actuate(c, s, 0, 0.0f);
    } else {
        s.i_f_end = s.i_f;  // the end of cycle k - 1
        if (k < c.cycles) actuate(c, s, k, applied);
    }
    // 2. the transit filter takes s_k
    float ph[C::T_MAX];
    for (int i = 0; i < nt; i++) {
        float acc = 0.0f;
        for (int m = 0; m < nt; m++) acc = acc + s.tp[i * nt + m] * c.th[m];
        ph[i] = acc;
    }
    const float floor_s = sample < 0.05f ? 0.05f : sample;
    const float noise = c.meas_noise * floor_s;
    float var_y = 0.0f, guess = 0.0f;
    for (int i = 0; i < nt; i++) var_y = var_y + ph[i] * c.th[i];
    var_y = (var_y + noise * noise) + 1.0e-6f;
    if (!(var_y >= 1.0e-6f)) var_y = 1.0e-6f;
    for (int i = 0; i < nt; i++) guess = guess + s.tx[i] * c.th[i];
    const float innov = sample - guess;
    for (int i = 0; i < nt; i++) s.tx[i] = s.tx[i] + (ph[i] / var_y) * innov;
    for (int i = 0; i < nt; i++)
        for (int m = 0; m < nt; m++) s.tp[i * nt + m] = s.tp[i * nt + m] - (ph[i] / var_y) * ph[m];
    const float released_k = s.tx[nc], released_prev = s.tx[nc + 1];
    float transit = 0.0f, transit_var = 0.0f, comp_end = 0.0f;
    for (int i = 0; i < nc; i++) transit = transit + s.tx[i];
    for (int i = 0; i < nc; i++)
        for (int m = 0; m < nc; m++) transit_var = transit_var + s.tp[i * nt + m];
    for (int i = 0; i < nc; i++) {
        float acc = 0.0f;
        for (int m = 0; m < nc; m++) acc = acc + c.tf[i * nt + m] * s.tx[m];
        comp_end = comp_end + (acc + s.tx[nc] * c.tf[i * nt + nc]);
    }
    // 3. the bank takes the separatrix at the end of cycle k - 1
    if (k > 0) {
        const float y = (s.exits + transit) * c.r_nom;
        const float y_var = (s.exit_var + transit_var) * c.r_nom2;
        const bool extracting = released_prev > c.gate && released_k > c.gate;
        update_bank<C, S, MISORDER>(c, s, k - 1, y, y_var, extracting);
    }
    s.exits = s.exits + sample;
    float w[C::K_MAX];
    weights(c, s, w);
    // 4. the nowcast: the newest residual current, while the beam extracts
    if (c.nowcast > 0.0f) {
        const float y_now = (s.exits + comp_end) * c.r_nom;
        s.residual = released_k > c.gate ? residual_at(c, s, k, y_now, w) : 0.0f;
    }
    const float ns = c.meas_noise * sample;
    s.exit_var = s.exit_var + ns * ns;
    // 5. the transit filter predicts tick k + 1
    float nx[C::T_MAX];
    for (int i = 0; i < nt; i++) {
        float acc = 0.0f;
        for (int m = 0; m < nt; m++) acc = acc + c.tf[i * nt + m] * s.tx[m];
        nx[i] = acc;
    }
    for (int i = 0; i < nt; i++) s.tx[i] = i == nc ? 1.0f : nx[i];
    float next_p[C::T_MAX * C::T_MAX];
    for (int i = 0; i < nt; i++) {  // tp <- tf tp tf^T + tq, one row of tf tp at a time
        float row[C::T_MAX];
        for (int m = 0; m < nt; m++) {
            float acc = 0.0f;
            SPILL_UNROLL(C::lanes)
            for (int l = 0; l < nt; l++) acc = acc + c.tf[i * nt + l] * s.tp[l * nt + m];
            row[m] = acc;
        }
        for (int m = 0; m < nt; m++) {
            float acc = 0.0f;
            SPILL_UNROLL(C::lanes)
            for (int l = 0; l < nt; l++) acc = acc + row[l] * c.tf[m * nt + l];
            nx[m] = acc;
        }
        for (int m = 0; m < nt; m++) next_p[i * nt + m] = nx[m];
    }
    for (int i = 0; i < nt * nt; i++) s.tp[i] = next_p[i];
    s.tp[nc * nt + nc] = s.tp[nc * nt + nc] + c.release_var;
    // 6. act on the ripple predicted for the middle of the cycle in which the action takes effect
    const float t = substep_time(c, float((k + c.latency) * c.substeps) + c.half_cycle);
    float a = 0.0f;
    for (int kk = 0; kk < c.nb; kk++) {
        const float* x = &s.x[kk * c.n];
        float phi[C::N_MAX];
        features(c, kk, t, phi);
        float current = 0.0f, slope = 0.0f;
        for (int i = 0; i < 2 * c.nh; i++) current = current + x[i] * phi[i];
        current = current + c.bias_gain * x[2 * c.nh];
        for (int h = 0; h < c.nh; h++) {  // d/dt of cos is -omega sin, of sin omega cos
            const float om = c.omega[kk * c.nh + h];
            slope = slope + x[h] * (-phi[c.nh + h] * om);
        }
        for (int h = 0; h < c.nh; h++) slope = slope + x[c.nh + h] * (phi[h] * c.omega[kk * c.nh + h]);
        a = a + w[kk] * -(current + c.tau * slope);
    }
    s.k = float(k + 1);
    const float out = c.action_gain * a - c.nowcast * s.residual;
    return finite_f(out) ? out : 0.0f;  // the caller converts it to fixed point
}

//! The state of one spill, for a config with static sizes (the generated project's kernel): a
//! latency queue as deep as the deepest latency the design takes.
template <class C>
struct State {
    float k, i_f, i_f_end, exits, exit_var, residual;
    float pending[C::latency_max > 1 ? C::latency_max - 1 : 1];
    float tx[C::nt], tp[C::nt * C::nt];
    float x[C::nb * C::n], p[C::nb * C::n * C::n], loglik[C::nb];
};

}  // namespace spill_obs

#endif
