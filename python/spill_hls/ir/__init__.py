"""The IR: the contract between the converter's frontend, the HLS backend, the estimator and the
emulator. It imports no torch and no Jinja."""

from spill_hls.ir.precision import Precision, canonical

__all__ = ["Precision", "canonical"]
