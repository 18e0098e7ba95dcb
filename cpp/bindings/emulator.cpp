// Python face of the emulator (spill_hls._core.emulator): a program dict (built from ir.json by
// spill_hls.verify.emulator, formats as (W, I, signed, q, o, N) tuples, constants as raw ints)
// in; numpy batches in and out.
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
    const auto t = h.cast<FormatTuple>();
    Format f{std::get<0>(t), std::get<1>(t), std::get<2>(t), spill_hls::fx::QMode(std::get<3>(t)),
             spill_hls::fx::OMode(std::get<4>(t)), std::get<5>(t)};
    if (const char* e = spill_hls::fx::format_error(f)) throw py::value_error(where + ": " + e);
    return f;
}

template <class T>
T get(const py::dict& d, const char* k, T dflt) {
    return d.contains(k) && !d[k].is_none() ? d[k].cast<T>() : dflt;
}

Const to_const(const py::dict& d, const char* k, const std::string& where) {
    Const c;
    if (!d.contains(k) || d[k].is_none()) return c;
    const py::dict cd = d[k].cast<py::dict>();
    c.f = to_format(cd["format"], where + "." + k);
    c.raw = cd["raw"].cast<std::vector<int64_t>>();
    return c;
}

Program to_program(const py::dict& d) {
    Program p;
    p.input = to_format(d["input"], "input");
    for (const auto& th : d["tensors"].cast<py::list>()) {
        const py::dict t = th.cast<py::dict>();
        TensorSpec s;
        s.name = t["name"].cast<std::string>();
        s.size = t["size"].cast<int>();
        s.f = to_format(t["format"], s.name);
        s.state = t["state"].cast<bool>();
        p.tensors.push_back(s);
    }
    for (const auto& th : d["tables"].cast<py::list>()) {
        const py::dict t = th.cast<py::dict>();
        TableSpec s;
        s.name = t["name"].cast<std::string>();
        s.size = t["size"].cast<int>();
        s.range = t["range"].cast<int>();
        s.index_f = to_format(t["index_format"], s.name);
        s.values = to_const(t, "values", s.name);
        p.tables.push_back(s);
    }
    for (const auto& lh : d["layers"].cast<py::list>()) {
        const py::dict l = lh.cast<py::dict>();
        LayerSpec s;
        s.op = l["op"].cast<std::string>();
        s.name = l["name"].cast<std::string>();
        s.inputs = l["inputs"].cast<std::vector<int>>();
        s.output = l["output"].cast<int>();
        s.accum = to_format(l["accum"], s.name + ".accum");
        s.relu = get<bool>(l, "relu", false);
        s.weight = to_const(l, "weight", s.name);
        s.bias = to_const(l, "bias", s.name);
        s.hidden = get<int>(l, "hidden", 0);
        if (l.contains("act")) s.act = to_format(l["act"], s.name + ".act");
        if (l.contains("table")) s.table = to_format(l["table"], s.name + ".table");
        s.w_ih = to_const(l, "w_ih", s.name);
        s.w_hh = to_const(l, "w_hh", s.name);
        s.b_ih = to_const(l, "b_ih", s.name);
        s.b_hh = to_const(l, "b_hh", s.name);
        s.sigmoid = get<int>(l, "sigmoid", -1);
        s.tanh = get<int>(l, "tanh", -1);
        s.buffer = get<int>(l, "buffer", -1);
        s.c_in = get<int>(l, "c_in", 0);
        s.c_out = get<int>(l, "c_out", 0);
        s.kernel = get<int>(l, "kernel", 0);
        s.dilation = get<int>(l, "dilation", 1);
        s.integral = get<int>(l, "integral", -1);
        s.prev_error = get<int>(l, "prev_error", -1);
        s.gains = to_const(l, "gains", s.name);
        s.limit = to_const(l, "limit", s.name);
        p.layers.push_back(s);
    }
    const py::dict o = d["output"].cast<py::dict>();
    p.output.source = o["source"].cast<int>();
    p.output.f = to_format(o["format"], "output");
    p.output.bound_raw = o["bound_raw"].cast<int64_t>();
    p.output.feedback = get<int>(o, "feedback", -1);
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
