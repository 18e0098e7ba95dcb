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
