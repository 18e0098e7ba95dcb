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
