"""spill-hls: Mu2e spill-regulation controllers from PyTorch to FPGA HLS C++, verified bit for bit."""

from typing import Any

__version__ = "0.1.0"

from spill_hls.registration import register as _register_env  # noqa: E402

_register_env()


def from_torch(module: Any, inputs: str = "error", clip: float | None = None) -> Any:
    """Your own nn.Module as a spill-hls controller (spill_hls.convert.torch_import.from_torch)."""
    from spill_hls.convert.torch_import import from_torch as _from_torch

    return _from_torch(module, inputs, clip)
