// The spill_hls._core extension: one module, each part of the core adds its bindings.
#include <pybind11/pybind11.h>

#include "bindings/registry.hpp"

PYBIND11_MODULE(_core, m) {
    m.doc() = "spill-hls C++ core: fixed-point arithmetic and the controller emulator";
    m.attr("__version__") = SPILL_HLS_VERSION;  // from CMake: written once, in __init__.py
    spill_hls::bind_all(m);
}
