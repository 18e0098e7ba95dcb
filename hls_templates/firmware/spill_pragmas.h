// HLS pragmas for Vitis HLS synthesis, invisible to a plain C++ compiler (so -Wall -Werror holds:
// g++ would warn about every unknown "#pragma HLS"). Vitis HLS defines __SYNTHESIS__ and reads
// _Pragma("HLS ...") exactly as it reads "#pragma HLS ...".
#ifndef SPILL_PRAGMAS_H
#define SPILL_PRAGMAS_H
#ifdef __SYNTHESIS__
#define SPILL_PRAGMA_STR(x) _Pragma(#x)
#define SPILL_PRAGMA(x) SPILL_PRAGMA_STR(x)
#else
#define SPILL_PRAGMA(x)
#endif
#endif
