// Python face of the emulator (spill_hls._core.emulator): a program dict (built from ir.json by
// spill_hls.verify.emulator, formats as (W, I, signed, q, o, N) tuples, constants as raw ints)
// in; numpy batches in and out. Every field an op needs is required: a missing, null or mistyped
// one is a ValueError naming it, never a default that would compute something else.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "bindings/registry.hpp"
#include "emulator/emulator.hpp"

namespace py = pybind11;
using namespace spill_hls::emu;

namespace {

using FormatTuple = std::tuple<int, int, bool, int, int, int>;

Format to_format(const py::handle& h, const std::string& where) {
    FormatTuple t;
    try {
        t = h.cast<FormatTuple>();
    } catch (const py::cast_error&) {
        throw py::value_error(where + ": a format must be (W, I, signed, q, o, N)");
    }
    Format f{std::get<0>(t), std::get<1>(t), std::get<2>(t), spill_hls::fx::QMode(std::get<3>(t)),
             spill_hls::fx::OMode(std::get<4>(t)), std::get<5>(t)};
    if (const char* e = spill_hls::fx::format_error(f)) throw py::value_error(where + ": " + e);
    return f;
}

py::dict as_dict(const py::handle& h, const std::string& where) {
    if (!py::isinstance<py::dict>(h)) throw py::value_error(where + ": expected a mapping");
    return py::reinterpret_borrow<py::dict>(h);
}

py::list as_list(const py::handle& h, const std::string& where) {
    if (!py::isinstance<py::list>(h)) throw py::value_error(where + ": expected a list");
    return py::reinterpret_borrow<py::list>(h);
}

/// A required field: missing, null or of another type is refused with the field's name.
template <class T>
T req(const py::dict& d, const char* k, const std::string& where) {
    if (!d.contains(k) || d[k].is_none()) throw py::value_error(where + ": missing field '" + k + "'");
    try {
        return d[k].cast<T>();
    } catch (const py::cast_error&) {
        throw py::value_error(where + ": field '" + k + "' has the wrong type or is out of range");
    }
}

/// An optional reference (the output's feedback tensor): null or absent is -1.
int opt_index(const py::dict& d, const char* k, const std::string& where) {
    return d.contains(k) && !d[k].is_none() ? req<int>(d, k, where) : -1;
}

Const to_const(const py::dict& d, const char* k, const std::string& where) {
    const py::dict cd = as_dict(req<py::object>(d, k, where), where + "." + k);
    Const c;
    c.f = to_format(req<py::object>(cd, "format", where + "." + k), where + "." + k);
    c.raw = req<std::vector<int64_t>>(cd, "raw", where + "." + k);
    return c;
}

/// A dense layer's bias may be absent (null): zeros of the weight's format.
Const opt_const(const py::dict& d, const char* k, const std::string& where) {
    return d.contains(k) && !d[k].is_none() ? to_const(d, k, where) : Const{};
}

Program to_program(const py::dict& d) {
    Program p;
    p.input = to_format(req<py::object>(d, "input", "program"), "input");
    for (const auto& th : as_list(req<py::object>(d, "tensors", "program"), "tensors")) {
        const py::dict t = as_dict(th, "tensors");
        TensorSpec s;
        s.name = req<std::string>(t, "name", "tensor");
        s.size = req<int>(t, "size", s.name);
        s.f = to_format(req<py::object>(t, "format", s.name), s.name);
        s.state = req<bool>(t, "state", s.name);
        p.tensors.push_back(s);
    }
    for (const auto& th : as_list(req<py::object>(d, "tables", "program"), "tables")) {
        const py::dict t = as_dict(th, "tables");
        TableSpec s;
        s.name = req<std::string>(t, "name", "table");
        s.size = req<int>(t, "size", s.name);
        s.range = req<int>(t, "range", s.name);
        s.index_f = to_format(req<py::object>(t, "index_format", s.name), s.name);
        s.values = to_const(t, "values", s.name);
        p.tables.push_back(s);
    }
    for (const auto& lh : as_list(req<py::object>(d, "layers", "program"), "layers")) {
        const py::dict l = as_dict(lh, "layers");
        LayerSpec s;
        s.name = req<std::string>(l, "name", "layer");
        s.op = req<std::string>(l, "op", s.name);
        s.inputs = req<std::vector<int>>(l, "inputs", s.name);
        s.output = req<int>(l, "output", s.name);
        s.accum = to_format(req<py::object>(l, "accum", s.name), s.name + ".accum");
        // each op's fields are all required: no defaults that could run another computation
        if (s.op == "dense" || s.op == "conv1d_stream") {
            s.relu = req<bool>(l, "relu", s.name);
            s.weight = to_const(l, "weight", s.name);
            s.bias = s.op == "dense" ? opt_const(l, "bias", s.name) : to_const(l, "bias", s.name);
        }
        if (s.op == "conv1d_stream") {
            s.buffer = req<int>(l, "buffer", s.name);
            s.c_in = req<int>(l, "c_in", s.name);
            s.c_out = req<int>(l, "c_out", s.name);
            s.kernel = req<int>(l, "kernel", s.name);
            s.dilation = req<int>(l, "dilation", s.name);
        } else if (s.op == "gru") {
            s.hidden = req<int>(l, "hidden", s.name);
            s.act = to_format(req<py::object>(l, "act", s.name), s.name + ".act");
            s.table = to_format(req<py::object>(l, "table", s.name), s.name + ".table");
            s.w_ih = to_const(l, "w_ih", s.name);
            s.w_hh = to_const(l, "w_hh", s.name);
            s.b_ih = to_const(l, "b_ih", s.name);
            s.b_hh = to_const(l, "b_hh", s.name);
            s.sigmoid = req<int>(l, "sigmoid", s.name);
            s.tanh = req<int>(l, "tanh", s.name);
        } else if (s.op == "pid") {
            s.integral = req<int>(l, "integral", s.name);
            s.prev_error = req<int>(l, "prev_error", s.name);
            s.gains = to_const(l, "gains", s.name);
            s.limit = to_const(l, "limit", s.name);
        }
        p.layers.push_back(s);
    }
    const py::dict o = as_dict(req<py::object>(d, "output", "program"), "output");
    p.output.source = req<int>(o, "source", "output");
    p.output.f = to_format(req<py::object>(o, "format", "output"), "output");
    p.output.bound_raw = req<int64_t>(o, "bound_raw", "output");
    p.output.feedback = opt_index(o, "feedback", "output");
    return p;
}

using InD = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::unique_ptr<Emulator> make(const py::dict& program, int batch, int threads) {
    try {
        return std::make_unique<Emulator>(to_program(program), batch, threads);
    } catch (const std::invalid_argument& e) {
        throw py::value_error(std::string("emulator: ") + e.what());
    }
}

py::tuple step(Emulator& em, InD s) {
    if (s.ndim() != 1 || s.shape(0) != em.batch())
        throw py::value_error("step: s must have shape (batch,) = (" + std::to_string(em.batch()) + ",)");
    py::array_t<double> action(em.batch());
    py::array_t<int64_t> raw(em.batch());
    const double* in = s.data();
    double* pa = action.mutable_data();
    int64_t* pr = raw.mutable_data();
    {
        py::gil_scoped_release release;
        em.step(in, pa, pr);
    }
    return py::make_tuple(action, raw);
}

py::dict counters(Emulator& em) {
    py::dict d;
    const Counters& c = em.counters();
    for (size_t i = 0; i < c.names.size(); ++i)
        d[py::str(c.names[i])] = py::make_tuple(c.saturations[i], c.wraps[i]);
    return d;
}

py::array_t<int64_t> tensor(Emulator& em, int i) {
    const auto& v = em.tensor(i);
    const int size = em.program().tensors.at(i).size;
    py::array_t<int64_t> out({em.batch(), size});
    std::copy(v.begin(), v.end(), out.mutable_data());
    return out;
}

}  // namespace

namespace spill_hls {
void bind_emulator(pybind11::module_& m) {
    auto e = m.def_submodule("emulator", "fixed-point emulator of a controller IR");
    py::class_<Emulator>(e, "Emulator")
        .def(py::init(&make), py::arg("program"), py::arg("batch"), py::arg("threads") = 1)
        .def_property_readonly("batch", &Emulator::batch)
        .def("reset", &Emulator::reset, py::arg("spills"), "Clear the state of the listed spills.")
        .def("step", &step, py::arg("s"),
             "Advance every spill one tick: s (batch,) -> (action float64, raw int64).")
        .def("counters", &counters, "{variable: (saturations, wraps)} since the last clear.")
        .def("clear_counters", [](Emulator& em) { em.counters().clear(); })
        .def_property("misround", &Emulator::misround, &Emulator::set_misround,
                      "Test only: quantise with the wrong rounding (TRN <-> RND).")
        .def("set_threads", &Emulator::set_threads, py::arg("threads"))
        .def("tensor", &tensor, py::arg("index"), "Raw words (batch, size) of tensor `index`.")
        .def_property_readonly("all_fast", &Emulator::all_fast,
                               "Whether every multiply-accumulate takes the exact fast path.");
}
}  // namespace spill_hls
