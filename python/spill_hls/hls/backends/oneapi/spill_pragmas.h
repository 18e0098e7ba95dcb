// Loop pragmas for the Intel oneAPI FPGA compiler, read only by its device compilation
// (icpx -fsycl -fintelfpga defines __SYCL_DEVICE_ONLY__ there); the C simulation and the host pass
// see nothing, so g++ -Wall -Werror holds.
//
// kernels.h states each loop's schedule once for both backends: SPILL_PRAGMA(HLS ...) lines are
// Vitis HLS's and vanish here; SPILL_UNROLL(n) on a loop is "#pragma unroll n", n set per layer in
// parameters.h (hls/backends/oneapi): the rolled remainder of the loop nest is what the reuse
// factor shares each multiplier over; SPILL_UNROLL_ALL is "#pragma unroll" (the whole loop).
#ifndef SPILL_PRAGMAS_H
#define SPILL_PRAGMAS_H
#define SPILL_PRAGMA(x)
#ifdef __SYCL_DEVICE_ONLY__
#define SPILL_INTEL_PRAGMA_STR(x) _Pragma(#x)
#define SPILL_UNROLL(n) SPILL_INTEL_PRAGMA_STR(unroll n)
#define SPILL_UNROLL_ALL SPILL_INTEL_PRAGMA_STR(unroll)
#else
#define SPILL_UNROLL(n)
#define SPILL_UNROLL_ALL
#endif
#endif
