// HLS pragmas for Vitis HLS synthesis, invisible to a plain C++ compiler (so -Wall -Werror holds:
// g++ would warn about every unknown "#pragma HLS"). Vitis HLS defines __SYNTHESIS__ and reads
// _Pragma("HLS ...") exactly as it reads "#pragma HLS ...".
//
// kernels.h states each loop's schedule once for both backends: SPILL_PRAGMA(HLS ...) lines (the
// function's PIPELINE II, ARRAY_PARTITION, ALLOCATION), SPILL_UNROLL(n) on a loop, here
// "HLS UNROLL factor = n" (parameters.h sets n per layer: hls/backends/vitis), and SPILL_UNROLL_ALL,
// "HLS UNROLL".
#ifndef SPILL_PRAGMAS_H
#define SPILL_PRAGMAS_H
#ifdef __SYNTHESIS__
#define SPILL_PRAGMA_STR(x) _Pragma(#x)
#define SPILL_PRAGMA(x) SPILL_PRAGMA_STR(x)
#else
#define SPILL_PRAGMA(x)
#endif
#define SPILL_UNROLL(n) SPILL_PRAGMA(HLS UNROLL factor = n)
#define SPILL_UNROLL_ALL SPILL_PRAGMA(HLS UNROLL)
#endif
