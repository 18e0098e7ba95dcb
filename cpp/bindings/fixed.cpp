// Placeholder until the fixed-point core lands: registers the fixed submodule.
#include "bindings/registry.hpp"

namespace spill_hls {
void bind_fixed(pybind11::module_& m) { m.def_submodule("fixed", "fixed-point core"); }
}  // namespace spill_hls
