// Declarations of the binding functions each part of the core provides.
#pragma once
#include <pybind11/pybind11.h>

namespace spill_hls {
void bind_fixed(pybind11::module_& m);     // fixed.cpp
void bind_emulator(pybind11::module_& m);  // emulator.cpp
void bind_training(pybind11::module_& m);  // training.cpp
inline void bind_all(pybind11::module_& m) {
    bind_fixed(m);
    bind_emulator(m);
    bind_training(m);
}
}  // namespace spill_hls
