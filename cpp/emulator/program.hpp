// The emulator's program: the IR (python/spill_hls/convert/IR.md) in plain C++ structs, with the
// precision strings already parsed into run-time formats and the constants as raw integers.
// The Python face (spill_hls.verify.emulator) fills these from ir.json; C++ knows no Python.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fixed/quantise.hpp"

namespace spill_hls::emu {

using fx::Format;

/// A constant array: raw integers of format f (row-major).
struct Const {
    Format f;
    std::vector<int64_t> raw;
};

/// A named variable of the datapath (input, layer result or persistent state).
struct TensorSpec {
    std::string name;
    int size = 1;
    Format f;
    bool state = false;
};

/// A sigmoid / tanh table: index = raw(index_f(x + range)), value = values[index].
struct TableSpec {
    std::string name;
    int size = 0;
    int range = 1;
    Format index_f;
    Const values;
};

/// One layer; the fields an op does not use stay empty. Indices refer to Program::tensors and
/// Program::tables.
struct LayerSpec {
    std::string op;  // "dense" | "gru" | "conv1d_stream" | "pid"
    std::string name;
    std::vector<int> inputs;
    int output = -1;
    Format accum;
    bool relu = false;
    // dense (and conv1d_stream, with n_in = c_in * kernel)
    Const weight, bias;  // bias.raw empty: zeros of the weight's format (the template's zeros)
    // gru
    int hidden = 0;
    Format act, table;
    Const w_ih, w_hh, b_ih, b_hh;
    int sigmoid = -1, tanh = -1;
    // conv1d_stream
    int buffer = -1, c_in = 0, c_out = 0, kernel = 0, dilation = 1;
    // pid
    int integral = -1, prev_error = -1;
    Const gains, limit;
};

struct OutputSpec {
    int source = -1;
    Format f;
    int64_t bound_raw = 0;
    int feedback = -1;
};

struct Program {
    Format input;
    std::vector<TensorSpec> tensors;
    std::vector<TableSpec> tables;
    std::vector<LayerSpec> layers;
    OutputSpec output;
};

}  // namespace spill_hls::emu
