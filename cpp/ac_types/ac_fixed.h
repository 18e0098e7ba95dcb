// ac_fixed for C simulation with g++ alone, on the spill-hls fixed-point core (see ac_int.h).
#pragma once
#include "ac_int.h"

/// Fixed point: value = raw * 2^-(W - I); S signed, Q quantisation, O overflow (AC_* modes).
template <int W, int I, bool S = true, ac_q_mode Q = AC_TRN, ac_o_mode O = AC_WRAP>
using ac_fixed = spill_hls::fx::Num<W, I, S, Q, O, 0, false>;
