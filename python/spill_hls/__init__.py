"""spill-hls: Mu2e spill-regulation controllers from PyTorch to FPGA HLS C++, verified bit for bit."""

__version__ = "0.1.0"

from spill_hls.registration import register as _register_env  # noqa: E402

_register_env()
