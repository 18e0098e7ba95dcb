// ac_int (and, through ac_fixed.h, ac_fixed) for C simulation with g++ alone, built on the
// spill-hls fixed-point core. Not the vendor's code: the semantics are those of the Intel/Mentor
// ac_types (cpp/fixed/quantise.hpp: the same quantiser, plus ties to odd), checked bit for bit
// against the vendor headers (tests/test_fixed_ac_vendor.py). The subset a generated kernel
// uses: construction from C numbers and other fixed types, exact + - * and compares, the
// AC_* modes, to_double / to_int, slc / set_slc, width / i_width / sign.
#pragma once
#ifndef SPILL_HLS_AC_TYPES
#define SPILL_HLS_AC_TYPES

#include "../fixed/fixed.hpp"

typedef spill_hls::fx::QMode ac_q_mode;
typedef spill_hls::fx::OMode ac_o_mode;
constexpr ac_q_mode AC_TRN = spill_hls::fx::TRN;
constexpr ac_q_mode AC_RND = spill_hls::fx::RND;
constexpr ac_q_mode AC_TRN_ZERO = spill_hls::fx::TRN_ZERO;
constexpr ac_q_mode AC_RND_ZERO = spill_hls::fx::RND_ZERO;
constexpr ac_q_mode AC_RND_INF = spill_hls::fx::RND_INF;
constexpr ac_q_mode AC_RND_MIN_INF = spill_hls::fx::RND_MIN_INF;
constexpr ac_q_mode AC_RND_CONV = spill_hls::fx::RND_CONV;
constexpr ac_q_mode AC_RND_CONV_ODD = spill_hls::fx::RND_CONV_ODD;
constexpr ac_o_mode AC_WRAP = spill_hls::fx::WRAP;
constexpr ac_o_mode AC_SAT = spill_hls::fx::SAT;
constexpr ac_o_mode AC_SAT_ZERO = spill_hls::fx::SAT_ZERO;
constexpr ac_o_mode AC_SAT_SYM = spill_hls::fx::SAT_SYM;

/// Integers of W bits: a double converts by floor (AC_TRN), then wraps (unlike ap_int's
/// truncation toward zero).
template <int W, bool S = true>
using ac_int = spill_hls::fx::Num<W, W, S, spill_hls::fx::TRN, spill_hls::fx::WRAP, 0, false>;

#endif  // SPILL_HLS_AC_TYPES
