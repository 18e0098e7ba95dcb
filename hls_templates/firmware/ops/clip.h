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
