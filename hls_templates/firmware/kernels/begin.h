// spill-hls kernels: the arithmetic of each IR layer op, as C++ templates over config structs
// (parameters.h). Every expression is evaluated in full precision, as ap_fixed does, and rounds
// only where it is assigned to a typed variable; the IR documents the same sequence
// (python/spill_hls/convert/IR.md), so the emulator computes the same bits. C++14, no dynamic
// memory, loops with constant bounds.
//
// Each kernel states its schedule for both backends (spill_pragmas.h, the backend's own):
// SPILL_PRAGMA(HLS ...) lines for Vitis HLS, SPILL_UNROLL_ALL on a loop that runs at once, and
// SPILL_UNROLL(CFG::...) on a loop, its unroll factor, set per layer in parameters.h by the backend
// (python/spill_hls/hls/backends/<name>), so that what the estimator costs is what the code asks the HLS
// compiler to build.
//
// The fixed-point types are ap_fixed (Vitis) or ac_fixed (oneAPI): the project's spill_types.h
// holds the little that differs. Constants (weights, biases, tables, PID gains) are arrays of raw
// words (weights.h): a C integer per value in the C simulation (spill_types.h), reinterpreted as
// their fixed type where they are read (word<T>). Plain integer arrays are static data, so a big
// weights.h compiles in a fraction of a second with any ap_types headers; an array of ap_fixed
// initialised from doubles costs one dynamic constructor per value (minutes with the vendor's).
#ifndef SPILL_KERNELS_H
#define SPILL_KERNELS_H

#include "spill_pragmas.h"  // the backend's: SPILL_PRAGMA (Vitis HLS) and SPILL_UNROLL (both)
#include "spill_types.h"
#include "spill_observer.h"  // after the pragmas: its row loops take SPILL_UNROLL

namespace spill {

// Table lookup: index = raw bits of index_t(x + range), an unsigned saturating type whose LSB is
// the table step: it rounds (or truncates) and clamps to [0, size - 1] by itself.
template <class TCFG, class in_t>
typename TCFG::value_t lookup(const in_t& x, const typename TCFG::raw_t table[TCFG::size]) {
    SPILL_PRAGMA(HLS INLINE)
    typename TCFG::index_t i = x + typename TCFG::range_t(TCFG::range);
    return word<typename TCFG::value_t>(table[low_bits<TCFG::index_bits>(i)]);
}
