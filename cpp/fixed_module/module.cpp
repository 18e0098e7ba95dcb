// The spill_hls._fixed extension: the fixed-point quantiser alone (the same bindings as
// spill_hls._core.fixed), so that what needs only formats and raw words, such as the IR, loads
// neither the emulator nor the training kernels.
#include <pybind11/pybind11.h>

#include "bindings/registry.hpp"

PYBIND11_MODULE(_fixed, m) {
    m.doc() = "spill-hls C++ core: the fixed-point quantiser alone";
    m.attr("__version__") = SPILL_HLS_VERSION;
    spill_hls::bind_fixed(m);
}
