"""The C++ emulator reads ir.json's own mapping (IR.to_dict(), one schema) and checks it even where
Python's validation is bypassed: a missing or mistyped required field is refused by name (no
defaults), sizes do not overflow, and a table index can never read outside its table (D1 at the
C++ boundary)."""

from __future__ import annotations

import copy

import pytest
from _tamper import set_path
from spill_hls._core import emulator as _emu

from spill_hls.convert.api import convert
from spill_hls.convert.precision import HLSConfig


@pytest.fixture(scope="module")
def programs(tmp_path_factory):
    root = tmp_path_factory.mktemp("prog")
    return {name: convert(f"builtin:{name}", root / name, HLSConfig()).to_dict() for name in ("gru16", "pid")}


def _refused(prog, needle):
    with pytest.raises(ValueError) as e:
        _emu.Emulator(prog, 2)
    assert needle in str(e.value), str(e.value)


def test_every_required_layer_field_is_named_when_missing(programs):
    for prog in programs.values():
        for i, ly in enumerate(prog["layers"]):
            for k in ly:  # every field of every op is read, and required (a null bias too) ...
                if k.endswith("reuse_factor"):
                    continue  # ... but reuse factors: pragmas and the estimate only, never a value
                p = copy.deepcopy(prog)
                del p["layers"][i][k]
                _refused(p, f"missing field '{k}'")
    p = copy.deepcopy(programs["gru16"])
    del p["layers"][2]["w_hh"]["raw"]
    _refused(p, "missing field 'raw'")
    for k in ("source", "precision", "bound_raw", "feedback"):
        p = copy.deepcopy(programs["pid"])
        del p["output"][k]
        _refused(p, f"missing field '{k}'")


@pytest.mark.parametrize(
    "path, value, needle",
    [
        (("tensors", 1, "size"), 1 << 40, "field 'size' has the wrong type or is out of range"),
        (("tensors", 1, "size"), "16", "field 'size'"),
        (("layers", 0, "inputs"), "e", "field 'inputs'"),
        (("layers", 0, "weight"), [1, 2], "expected a mapping"),
        (("tables", 0, "index_precision"), "ap_ufixed<42,4>", "index format"),
        (("tables", 0, "index_precision"), "ap_ufixed<32,4>", "index format"),
        (("tables", 0, "index_precision"), [10, 4], "a precision must be a string"),
        (("tables", 0, "index_precision"), "ap_ufixed<10,4,AP_BAD>", "field 'index_precision': "),
        (("layers", 0, "output"), "nonesuch", "no tensor named 'nonesuch'"),
        (("layers", 2, "sigmoid"), "tanh_", "no table named 'tanh_'"),
        (("layers", 0, "activation"), "gelu", "is not linear or relu"),
        (("layers", 0, "op"), "lstm", "unknown op 'lstm'"),
        (("layers", 0, "n_in"), True, "field 'n_in' has the wrong type"),
        (("layers",), {}, "expected a list"),
    ],
)
def test_mistyped_fields_refused(programs, path, value, needle):
    p = copy.deepcopy(programs["gru16"])
    set_path(p, path, value)
    _refused(p, needle)


def test_conv_buffer_size_check_does_not_overflow(tmp_path):
    import torch

    from spill_hls.artifact import save_model
    from spill_hls.controllers import TCNController

    torch.manual_seed(0)
    save_model(tmp_path / "tcn.pt", TCNController(4, 3, (1, 2, 4), clip=20.0).eval())
    prog = convert(tmp_path / "tcn.pt", tmp_path / "p", HLSConfig()).to_dict()
    ly = next(ly for ly in prog["layers"] if ly["op"] == "conv1d_stream")
    ly["dilation"] = 1 << 30  # (k - 1) * d in 32 bits would wrap
    _refused(prog, "conv shapes")
