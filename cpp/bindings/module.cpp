// The spill_hls._core extension: one module, each part of the core adds its bindings.
#include <pybind11/pybind11.h>

#include "bindings/registry.hpp"

PYBIND11_MODULE(_core, m) {
    m.doc() = "spill-hls C++ core: fixed-point arithmetic and the controller emulator";
    m.attr("__version__") = "0.1.0";
    spill_hls::bind_all(m);
}
