// The core's run-time Format from spill_hls.fixed.Format.spec, the (W, I, signed, q, o, N) tuple
// with the vendor's mode numbering: one conversion for every binding. It does not check the
// format; fx::format_error says what is wrong with it.
#pragma once

#include <tuple>

#include "fixed/quantise.hpp"

namespace spill_hls {

using FormatTuple = std::tuple<int, int, bool, int, int, int>;  // W, I, signed, q, o, N

inline fx::Format from_tuple(const FormatTuple& t) {
    return fx::Format{
        std::get<0>(t), std::get<1>(t), std::get<2>(t), fx::QMode(std::get<3>(t)), fx::OMode(std::get<4>(t)),
        std::get<5>(t)};
}

}  // namespace spill_hls
