// Python face of the fixed-point core (spill_hls._core.fixed): numpy arrays in and out; every
// value goes through the one run-time quantiser of cpp/fixed/quantise.hpp.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <stdexcept>
#include <tuple>

#include "bindings/format.hpp"
#include "bindings/registry.hpp"
#include "fixed/fast.hpp"
#include "fixed/quantise.hpp"

namespace py = pybind11;
namespace fx = spill_hls::fx;
using spill_hls::fx::Format;
using spill_hls::fx::u128;

namespace {

using spill_hls::FormatTuple;

Format to_format(const FormatTuple& t) {
    const Format f = spill_hls::from_tuple(t);
    if (const char* e = spill_hls::fx::format_error(f)) throw py::value_error(e);
    return f;
}

using InD = py::array_t<double, py::array::c_style | py::array::forcecast>;
using InI = py::array_t<long long, py::array::c_style | py::array::forcecast>;

template <class Out>
py::array_t<Out> like(const py::array& a) {
    std::vector<py::ssize_t> shape(a.shape(), a.shape() + a.ndim());
    return py::array_t<Out>(shape);
}

/// Raw bits of each double: one int64 array (sign-extended; a 64-bit unsigned raw as its two's
/// complement) for W <= 64, else (low 64 bits as uint64, high 64 bits as int64). general=True
/// forces the general path (test-only: the fast path must agree with it bit for bit).
py::object quantize_raw(InD x, const FormatTuple& ft, bool general) {
    const Format f = to_format(ft);
    const double* in = x.data();
    const py::ssize_t n = x.size();
    if (f.W <= 64) {
        auto out = like<int64_t>(x);
        int64_t* po = out.mutable_data();
        {
            py::gil_scoped_release release;
            if (!general && fx::fast_format(f)) {
                fx::fast_quantise<int64_t>(f, in, po, long(n));
            } else {
                for (py::ssize_t i = 0; i < n; ++i) po[i] = fx::general_raw(f, in[i]);
            }
        }
        return std::move(out);
    }
    auto lo = like<unsigned long long>(x);
    auto hi = like<long long>(x);
    unsigned long long* plo = lo.mutable_data();
    long long* phi = hi.mutable_data();
    {
        py::gil_scoped_release release;
        for (py::ssize_t i = 0; i < n; ++i) {
            const auto v = fx::extend(fx::quantise_double(f, in[i]), f.W, f.S);
            plo[i] = (unsigned long long)(u128(v));
            phi[i] = (long long)(v >> 64);
        }
    }
    return py::make_tuple(lo, hi);
}

/// The represented value of each double (nearest double); general=True as in quantize_raw.
py::array_t<double> quantize(InD x, const FormatTuple& ft, bool general) {
    const Format f = to_format(ft);
    auto out = like<double>(x);
    const double* in = x.data();
    double* po = out.mutable_data();
    const py::ssize_t n = x.size();
    {
        py::gil_scoped_release release;
        if (!general && fx::fast_format(f)) {
            fx::fast_quantise<double>(f, in, po, long(n));
        } else {
            for (py::ssize_t i = 0; i < n; ++i)
                po[i] = fx::bits_to_double(fx::quantise_double(f, in[i]), f.W, f.F(), f.S);
        }
    }
    return out;
}

/// Raw bits of format src (at most 64 bits, as int64; an unsigned 64-bit raw as its two's
/// complement) converted into format dst; returns (lo, hi) like quantize_raw.
py::tuple convert_raw(InI raw, const FormatTuple& st, const FormatTuple& dt) {
    const Format s = to_format(st), d = to_format(dt);
    if (s.W > 64) throw py::value_error("source raw integers are limited to 64 bits");
    auto lo = like<unsigned long long>(raw);
    auto hi = like<long long>(raw);
    const long long* in = raw.data();
    for (py::ssize_t i = 0; i < raw.size(); ++i) {
        const auto x = spill_hls::fx::exact_from_bits(u128((unsigned long long)in[i]), s.W, s.F(), s.S);
        const auto v = spill_hls::fx::extend(spill_hls::fx::quantise(d, x), d.W, d.S);
        lo.mutable_data()[i] = (unsigned long long)(u128(v));
        hi.mutable_data()[i] = (long long)(v >> 64);
    }
    return py::make_tuple(lo, hi);
}

py::array_t<double> raw_to_double(InI raw, const FormatTuple& ft) {
    const Format f = to_format(ft);
    if (f.W > 64) throw py::value_error("raw integers are limited to 64 bits");
    auto out = like<double>(raw);
    for (py::ssize_t i = 0; i < raw.size(); ++i)
        out.mutable_data()[i] =
            spill_hls::fx::bits_to_double(u128((unsigned long long)raw.data()[i]), f.W, f.F(), f.S);
    return out;
}

py::object format_error(const FormatTuple& ft) {
    const char* e = spill_hls::fx::format_error(spill_hls::from_tuple(ft));
    return e ? py::object(py::str(e)) : py::object(py::none());
}

}  // namespace

namespace spill_hls {
void bind_fixed(pybind11::module_& m) {
    auto f = m.def_submodule("fixed", "fixed-point core (run-time quantiser)");
    f.doc() = "Formats are tuples (W, I, signed, q, o, N) with the vendor's mode numbers.";
    f.def("quantize_raw", &quantize_raw, py::arg("x"), py::arg("format"), py::arg("general") = false,
          "Quantise doubles to raw integers: int64 for W <= 64, else (low 64 bits as uint64, "
          "high 64 bits as int64). general=True forces the general path (tests).");
    f.def("quantize", &quantize, py::arg("x"), py::arg("format"), py::arg("general") = false,
          "Quantise doubles; returns the represented values (nearest double). general=True "
          "forces the general path (tests).");
    f.def(
        "fast_format", [](const FormatTuple& ft) { return fx::fast_format(to_format(ft)); },
        py::arg("format"), "Does quantize take the fast path for this format?");
    f.def("convert_raw", &convert_raw, py::arg("raw"), py::arg("src"), py::arg("dst"),
          "Fixed-to-fixed assignment of raw integers; returns (lo, hi) halves.");
    f.def("raw_to_double", &raw_to_double, py::arg("raw"), py::arg("format"));
    f.def("format_error", &format_error, py::arg("format"),
          "None if the format is supported, else the reason.");
    f.attr("MAX_VALUE_WIDTH") = spill_hls::fx::kMaxValueWidth;
    f.attr("MAX_WIDTH") = spill_hls::fx::kMaxWidth;
}
}  // namespace spill_hls
