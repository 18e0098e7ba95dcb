// The emulator's program: ir.json (python/spill_hls/convert/IR.md) in plain C++ structs, with
// ir.json's own field names. The parts are in emulator/parts.hpp, each op's fields (and how they
// are read) in emulator/ops/<op>.hpp. The list of ops is not written anywhere: CMake generates
// emulator/all_ops.hpp from the headers in emulator/ops/ (cpp/emulator/ops.cmake). The Python face
// (cpp/bindings/emulator.cpp) reads ir.json's mapping into these; C++ knows no Python.
#pragma once

#include <string>
#include <variant>
#include <vector>

#include "emulator/all_ops.hpp"  // generated: every emulator/ops/*.hpp and SPILL_HLS_OP_TYPES
#include "emulator/parts.hpp"

namespace spill_hls::emu {

/// Every op the emulator runs; ir.json's `op` is one of their OP names.
using OpFields = std::variant<SPILL_HLS_OP_TYPES>;

/// One layer: the common fields and its op's own.
struct LayerSpec : LayerHead {
    OpFields fields;
};

struct Program {
    Format input_precision;
    std::vector<TensorSpec> tensors;
    std::vector<TableSpec> tables;
    std::vector<LayerSpec> layers;
    OutputSpec output;
};

/// The fields of op `op`, read by its own `read` from `f` (the reader of one ir.json layer: see
/// cpp/bindings/emulator.cpp); an unknown op is refused by `f.fail`.
template <class Fields, size_t I = 0>
OpFields read_op(const std::string& op, const Fields& f) {
    if constexpr (I == std::variant_size_v<OpFields>) {
        f.fail("op", "unknown op '" + op.substr(0, 40) + "'");
    } else {
        using T = std::variant_alternative_t<I, OpFields>;
        if (op == T::OP) return T::read(f);
        return read_op<Fields, I + 1>(op, f);
    }
}

}  // namespace spill_hls::emu
