// Python face of the training kernels (spill_hls._core.training): float32 numpy arrays in and
// out, the GIL released while they run. spill_hls.training.gru_kernel wraps them for autograd.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>

#include "bindings/registry.hpp"
#include "training/gru_sequence.hpp"

namespace py = pybind11;
namespace tr = spill_hls::training;

namespace {

using InF = py::array_t<float, py::array::c_style | py::array::forcecast>;

void need(const InF& a, std::initializer_list<int64_t> shape, const char* name) {
    bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
    int i = 0;
    for (int64_t n : shape) ok = ok && a.shape(i++) == n;
    if (!ok) throw py::value_error(std::string(name) + " has the wrong shape");
}

tr::GruShape shape_of(const InF& x, const InF& w_hh) {
    if (x.ndim() != 3) throw py::value_error("x must be (B, T, I)");
    if (w_hh.ndim() != 2 || w_hh.shape(0) != 3 * w_hh.shape(1)) throw py::value_error("w_hh must be (3H, H)");
    return {x.shape(0), x.shape(1), x.shape(2), w_hh.shape(1)};
}

tr::GruWeights weights_of(const tr::GruShape& s, const InF& w_ih, const InF& w_hh, const InF& b_ih,
                          const InF& b_hh) {
    need(w_ih, {3 * s.H, s.I}, "w_ih");
    need(b_ih, {3 * s.H}, "b_ih");
    need(b_hh, {3 * s.H}, "b_hh");
    return {w_ih.data(), w_hh.data(), b_ih.data(), b_hh.data()};
}

py::tuple gru_forward(InF x, InF w_ih, InF w_hh, InF b_ih, InF b_hh, int threads) {
    const tr::GruShape s = shape_of(x, w_hh);
    const tr::GruWeights w = weights_of(s, w_ih, w_hh, b_ih, b_hh);
    if (threads < 1) throw py::value_error("threads must be >= 1");
    py::array_t<float> hs({s.B, s.T, s.H}), cache(tr::gru_cache_size(s));
    float* ph = hs.mutable_data();
    float* pc = cache.mutable_data();
    {
        py::gil_scoped_release release;
        tr::gru_forward(s, x.data(), w, ph, pc, threads);
    }
    return py::make_tuple(hs, cache);
}

py::tuple gru_backward(InF dhs, InF x, InF cache, InF w_ih, InF w_hh, InF b_ih, InF b_hh, int threads) {
    const tr::GruShape s = shape_of(x, w_hh);
    const tr::GruWeights w = weights_of(s, w_ih, w_hh, b_ih, b_hh);
    need(dhs, {s.B, s.T, s.H}, "dhs");
    need(cache, {tr::gru_cache_size(s)}, "cache");
    if (threads < 1) throw py::value_error("threads must be >= 1");
    py::array_t<float> dx({s.B, s.T, s.I}), d_ih({3 * s.H, s.I}), d_hh({3 * s.H, s.H}), db_ih(3 * s.H),
        db_hh(3 * s.H);
    float* px = dx.mutable_data();
    const tr::GruGrads g{d_ih.mutable_data(), d_hh.mutable_data(), db_ih.mutable_data(),
                         db_hh.mutable_data()};
    {
        py::gil_scoped_release release;
        tr::gru_backward(s, dhs.data(), x.data(), cache.data(), w, px, g, threads);
    }
    return py::make_tuple(dx, d_ih, d_hh, db_ih, db_hh);
}

}  // namespace

namespace spill_hls {
void bind_training(py::module_& m) {
    auto t =
        m.def_submodule("training", "training kernels: a GRU over whole sequences, forward and backward");
    t.def("gru_forward", &gru_forward, py::arg("x"), py::arg("w_ih"), py::arg("w_hh"), py::arg("b_ih"),
          py::arg("b_hh"), py::arg("threads") = 1,
          "one GRU layer over x (B, T, I) from h_0 = 0 -> (hs (B, T, H), cache)");
    t.def("gru_backward", &gru_backward, py::arg("dhs"), py::arg("x"), py::arg("cache"), py::arg("w_ih"),
          py::arg("w_hh"), py::arg("b_ih"), py::arg("b_hh"), py::arg("threads") = 1,
          "gradients from dL/dhs (B, T, H) -> (dx, dw_ih, dw_hh, db_ih, db_hh)");
}
}  // namespace spill_hls
