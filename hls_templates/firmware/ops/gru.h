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
