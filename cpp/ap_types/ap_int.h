// ap_int / ap_uint (and, through ap_fixed.h, ap_fixed / ap_ufixed) for C simulation with g++
// alone, built on the spill-hls fixed-point core. Not the vendor's code: the semantics are those
// of Xilinx ap_types (see cpp/fixed/quantise.hpp), checked bit for bit against the vendor headers.
#pragma once
#ifndef SPILL_HLS_AP_TYPES
#define SPILL_HLS_AP_TYPES

#include "../fixed/fixed.hpp"

typedef spill_hls::fx::QMode ap_q_mode;
typedef spill_hls::fx::OMode ap_o_mode;
constexpr ap_q_mode AP_RND = spill_hls::fx::RND;
constexpr ap_q_mode AP_RND_ZERO = spill_hls::fx::RND_ZERO;
constexpr ap_q_mode AP_RND_MIN_INF = spill_hls::fx::RND_MIN_INF;
constexpr ap_q_mode AP_RND_INF = spill_hls::fx::RND_INF;
constexpr ap_q_mode AP_RND_CONV = spill_hls::fx::RND_CONV;
constexpr ap_q_mode AP_TRN = spill_hls::fx::TRN;
constexpr ap_q_mode AP_TRN_ZERO = spill_hls::fx::TRN_ZERO;
constexpr ap_o_mode AP_SAT = spill_hls::fx::SAT;
constexpr ap_o_mode AP_SAT_ZERO = spill_hls::fx::SAT_ZERO;
constexpr ap_o_mode AP_SAT_SYM = spill_hls::fx::SAT_SYM;
constexpr ap_o_mode AP_WRAP = spill_hls::fx::WRAP;
constexpr ap_o_mode AP_WRAP_SM = spill_hls::fx::WRAP_SM;

typedef long long ap_slong;
typedef unsigned long long ap_ulong;

/// Signed and unsigned integers of W bits: C semantics (truncation toward zero, wrap-around).
template <int W>
using ap_int = spill_hls::fx::Int<W, true>;
template <int W>
using ap_uint = spill_hls::fx::Int<W, false>;

/// Fixed point: value = raw * 2^-(W - I); Q quantisation, O overflow, N saturation bits.
template <int W, int I, ap_q_mode Q = AP_TRN, ap_o_mode O = AP_WRAP, int N = 0>
using ap_fixed = spill_hls::fx::Num<W, I, true, Q, O, N, false>;
template <int W, int I, ap_q_mode Q = AP_TRN, ap_o_mode O = AP_WRAP, int N = 0>
using ap_ufixed = spill_hls::fx::Num<W, I, false, Q, O, N, false>;

#endif  // SPILL_HLS_AP_TYPES
