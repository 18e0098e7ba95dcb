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
