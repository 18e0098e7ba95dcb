// Python face of the emulator (spill_hls._core.emulator): ir.json's own mapping in
// (IR.to_dict(), the schema of python/spill_hls/convert/IR.md, with its field names: tensors and
// tables named, precisions as strings, constants with their raw words); numpy batches in and out.
// Every field that takes part in the arithmetic is required: a missing, null or mistyped one is a
// ValueError naming it, never a default that would compute something else. Reuse factors set
// pragmas and the estimate only (IR.md: they never change a value) and are not read. Precision strings are
// parsed by the one parser, spill_hls.fixed.parse_format; each op reads its own fields
// (emulator/ops/<op>.hpp).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "bindings/format.hpp"
#include "bindings/registry.hpp"
#include "emulator/emulator.hpp"

namespace py = pybind11;
using namespace spill_hls::emu;

namespace {

using spill_hls::FormatTuple;
using Names = std::map<std::string, int>;

/// The fields of one ir.json object, read by name; `where` names the object in every refusal.
class Fields {
  public:
    Fields(const py::handle& h, std::string where, const Names* tensors = nullptr,
           const Names* tables = nullptr)
        : where_(std::move(where)), tensors_(tensors), tables_(tables) {
        if (!py::isinstance<py::dict>(h)) throw py::value_error(where_ + ": expected a mapping");
        d_ = py::reinterpret_borrow<py::dict>(h);
    }

    [[noreturn]] void fail(const char* k, const std::string& why) const {
        throw py::value_error(where_ + ": field '" + k + "': " + why);
    }

    /// Present and not null.
    bool has(const char* k) const { return d_.contains(k) && !d_[k].is_none(); }

    /// A field that may be null (a dense layer's bias, the output's feedback), but not absent.
    bool is_null(const char* k) const {
        if (!d_.contains(k)) throw py::value_error(where_ + ": missing field '" + k + "'");
        return d_[k].is_none();
    }

    py::object get(const char* k) const {
        if (!has(k)) throw py::value_error(where_ + ": missing field '" + k + "'");
        return d_[k];
    }

    template <class T>
    T as(const char* k) const {
        const py::object v = get(k);
        // a bool is not a number here, and a string is not a list of anything
        if constexpr (!std::is_same_v<T, bool>)
            if (py::isinstance<py::bool_>(v)) wrong(k);
        if constexpr (!std::is_same_v<T, std::string>)
            if (py::isinstance<py::str>(v)) wrong(k);
        try {
            return v.cast<T>();
        } catch (const py::cast_error&) {
            wrong(k);
        }
    }

    int integer(const char* k) const { return as<int>(k); }
    int64_t int64(const char* k) const { return as<int64_t>(k); }
    double number(const char* k) const { return as<double>(k); }
    std::string text(const char* k) const { return as<std::string>(k); }

    /// A precision string, parsed by spill_hls.fixed.parse_format and checked by the core.
    Format precision(const char* k) const {
        const py::object v = get(k);
        if (!py::isinstance<py::str>(v)) fail(k, "a precision must be a string like 'ap_fixed<16,6>'");
        FormatTuple t;
        try {
            t = py::module_::import("spill_hls.fixed")
                    .attr("parse_format")(v)
                    .attr("spec")
                    .cast<FormatTuple>();
        } catch (py::error_already_set& e) {
            fail(k, py::str(e.value()).cast<std::string>());
        }
        const Format f = spill_hls::from_tuple(t);
        if (const char* e = spill_hls::fx::format_error(f)) fail(k, e);
        return f;
    }

    /// A Const {shape, precision, source, raw}: the emulator reads shape, precision and raw.
    Const constant(const char* k) const {
        const Fields c(get(k), where_ + "." + k);
        Const out;
        out.shape = c.as<std::vector<int64_t>>("shape");
        out.precision = c.precision("precision");
        out.raw = c.as<std::vector<int64_t>>("raw");
        int64_t n = 1;
        for (int64_t s : out.shape) {
            if (s < 0 || s > (int64_t(1) << 40)) c.fail("shape", "a dimension outside [0, 2^40]");
            n *= s;
            if (n > (int64_t(1) << 40)) c.fail("shape", "too many values");
        }
        if (n != int64_t(out.raw.size())) c.fail("raw", "its length does not match the shape");
        return out;
    }

    int tensor(const char* k) const { return ref(k, tensors_, "tensor"); }
    int table(const char* k) const { return ref(k, tables_, "table"); }
    std::vector<int> tensor_list(const char* k) const {
        std::vector<int> out;
        for (const std::string& n : as<std::vector<std::string>>(k))
            out.push_back(lookup(k, tensors_, "tensor", n));
        return out;
    }

    py::list list(const char* k) const {
        const py::object v = get(k);
        if (!py::isinstance<py::list>(v)) fail(k, "expected a list");
        return py::reinterpret_borrow<py::list>(v);
    }

  private:
    py::dict d_;
    std::string where_;
    const Names* tensors_;
    const Names* tables_;

    [[noreturn]] void wrong(const char* k) const {
        throw py::value_error(where_ + ": field '" + k + "' has the wrong type or is out of range");
    }
    int ref(const char* k, const Names* names, const char* what) const {
        return lookup(k, names, what, text(k));
    }
    int lookup(const char* k, const Names* names, const char* what, const std::string& n) const {
        if (names != nullptr) {
            const auto it = names->find(n);
            if (it != names->end()) return it->second;
        }
        fail(k, std::string("no ") + what + " named '" + n.substr(0, 40) + "'");
    }
};

Program to_program(const py::handle& h) {
    const Fields top(h, "ir");
    Program p;
    p.input_precision = top.precision("input_precision");
    Names tensors, tables;
    for (const auto& th : top.list("tensors")) {
        TensorSpec s;
        s.name = Fields(th, "tensors").text("name");
        const Fields t(th, "tensor " + s.name);
        s.size = t.integer("size");
        s.precision = t.precision("precision");
        s.role = t.text("role");
        if (!tensors.emplace(s.name, int(p.tensors.size())).second)
            t.fail("name", "a second tensor of this name");
        p.tensors.push_back(s);
    }
    for (const auto& th : top.list("tables")) {
        TableSpec s;
        s.name = Fields(th, "tables").text("name");
        const Fields t(th, "table " + s.name);
        s.size = t.integer("size");
        const double r = t.number("range");
        if (!(r >= 1 && r <= double(1 << 30) && double(int(r)) == r))
            t.fail("range", "not an integer in [1, 2^30]");
        s.range = int(r);
        s.index_precision = t.precision("index_precision");
        s.values = t.constant("values");
        if (!tables.emplace(s.name, int(p.tables.size())).second)
            t.fail("name", "a second table of this name");
        p.tables.push_back(s);
    }
    for (const auto& lh : top.list("layers")) {
        const std::string name = Fields(lh, "layers").text("name");
        const Fields l(lh, name, &tensors, &tables);
        LayerSpec s;
        s.name = name;
        s.op = l.text("op");
        s.inputs = l.tensor_list("inputs");
        s.output = l.tensor("output");
        s.accum = l.precision("accum");
        s.fields = read_op(s.op, l);  // each op's fields are all required: no defaults
        p.layers.push_back(s);
    }
    const Fields o(top.get("output"), "output", &tensors);
    p.output.source = o.tensor("source");
    p.output.precision = o.precision("precision");
    p.output.bound_raw = o.int64("bound_raw");
    p.output.feedback = o.is_null("feedback") ? -1 : o.tensor("feedback");  // null: no feedback
    return p;
}

using InD = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::unique_ptr<Emulator> make(const py::dict& ir, int batch, int threads) {
    try {
        return std::make_unique<Emulator>(to_program(ir), batch, threads);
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
        .def(py::init(&make), py::arg("ir"), py::arg("batch"), py::arg("threads") = 1,
             "The emulator of an IR's mapping (spill_hls.ir.IR.to_dict(), the ir.json schema).")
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
