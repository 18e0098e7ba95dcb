"""The converter: model.pt -> typed IR (spill_hls.ir) -> rendered HLS project (firmware, testbench,
csim, Vitis script)."""

from spill_hls.ir import IR, IR_FORMAT, IR_VERSION, load_ir

__all__ = ["IR", "IR_FORMAT", "IR_VERSION", "load_ir"]
