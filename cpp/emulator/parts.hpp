// The plain parts of the emulator's program, named as in ir.json (python/spill_hls/convert/IR.md,
// section 2): a precision is a run-time format, a constant its raw words, a reference to a tensor
// or table (a name in ir.json) its index. cpp/bindings/emulator.cpp reads them from ir.json's
// mapping; C++ knows no Python.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fixed/quantise.hpp"

namespace spill_hls::emu {

using fx::Format;

/// A constant array (ir.json Const): raw words of `precision`, row-major, `shape` as in the IR.
struct Const {
    std::vector<int64_t> shape;
    Format precision;
    std::vector<int64_t> raw;
};

/// A named variable of the datapath (ir.json Tensor).
struct TensorSpec {
    std::string name;
    int size = 1;
    Format precision;
    std::string role;  // "input" | "activation" | "state" | "output"
    bool state() const { return role == "state"; }
};

/// A sigmoid / tanh table (ir.json Table): index = raw(index_precision(x + range)), value = values[index].
struct TableSpec {
    std::string name;
    int size = 0;
    int range = 1;
    Format index_precision;
    Const values;
};

/// The output stage (ir.json Output): action = precision(clamp(source, -bound, bound)).
struct OutputSpec {
    int source = -1;
    Format precision;
    int64_t bound_raw = 0;
    int feedback = -1;  // null in ir.json: none
};

/// A dense or conv layer's `activation` field.
enum class Activation { linear, relu };

/// The fields every op has (ir.json Layer, the common part).
struct LayerHead {
    std::string op, name;
    std::vector<int> inputs;
    int output = -1;
    Format accum;  // (reuse factors set pragmas and the estimate only: the emulator has none)
};

}  // namespace spill_hls::emu
