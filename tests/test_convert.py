"""spill-hls convert: projects for GRU (two sizes), a dilated TCN and a PID build, pass their ctest,
and follow the float model; what cannot be represented is refused with one line."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch
from _models import unit_gain_tcn

from spill_hls.artifact import save_model
from spill_hls.cli import main
from spill_hls.controllers import GRUController, PIDController, TCNController
from spill_hls.convert.api import convert
from spill_hls.convert.precision import HLSConfig, apply_overrides
from spill_hls.hls.vectors import float_actions
from spill_hls.ir import load_ir
from spill_hls.ir.precision import Precision

pytestmark = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None,
    reason="cmake and g++ are needed for the csim",
)


def _models() -> dict[str, object]:
    torch.manual_seed(1)
    return {
        "gru4": GRUController(4, clip=20.0),
        "gru16": GRUController(16),
        "pid": PIDController(2.0, 0.5, 0.1, clip=20.0),
        "tcn": unit_gain_tcn(),
    }


def _build(project: Path, build: Path, *cmake_args: str) -> subprocess.CompletedProcess:
    subprocess.run(
        ["cmake", "-S", str(project), "-B", str(build), *cmake_args], check=True, capture_output=True
    )
    subprocess.run(["cmake", "--build", str(build), "-j2"], check=True, capture_output=True)
    return subprocess.run(
        ["ctest", "--test-dir", str(build), "--output-on-failure"], capture_output=True, text=True
    )


@pytest.fixture(scope="module")
def projects(tmp_path_factory):
    """Each model saved, converted and its csim built and tested once for the whole module."""
    root = tmp_path_factory.mktemp("convert")
    out = {}
    for name, c in _models().items():
        model = save_model(root / f"{name}.pt", c)
        project = root / name
        precision = "ap_fixed<24,6,AP_RND,AP_SAT>" if name == "tcn" else None
        ir = convert(model, project, apply_overrides(HLSConfig(), precision=precision))
        out[name] = (c, ir, project, _build(project, project / "build"))
    return out


def _csim_values(project: Path, build: str = "build") -> np.ndarray:
    ir = load_ir(project)
    raw = np.loadtxt(project / build / "csim_output.txt", dtype=np.int64)
    return raw * Precision.parse(ir.output.precision).lsb


def _error_line(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


@pytest.mark.parametrize("name", ["gru4", "gru16", "tcn", "pid"])
def test_project_builds_and_ctest_passes(projects, name):
    _, ir, project, ctest = projects[name]
    assert ctest.returncode == 0, ctest.stdout
    assert "PASS" in ctest.stdout or "100% tests passed" in ctest.stdout
    for f in (
        "firmware/controller.cpp",
        "firmware/weights.h",
        "tb/testbench.cpp",
        "build_prj.tcl",
        "README.md",
        "include/ap_types/ap_fixed.h",
        "tb_data/inputs.txt",
        "tb_data/expected.txt",
    ):
        assert (project / f).is_file(), f
    assert load_ir(project).to_dict() == ir.to_dict()
    assert len(np.loadtxt(project / "build" / "csim_output.txt")) == 20 * 430


def test_dilated_tcn_csim_follows_float_within_the_precision_bound(projects):
    """The hls4ml trap: a dilated Conv1d computed as undilated. csim must follow the dilated model."""
    c, ir, project, _ = projects["tcn"]
    header = (project / "tb_data" / "expected.txt").read_text().splitlines()[:4]
    assert "# bound worst-case" in header
    tol = float(next(h for h in header if h.startswith("# tolerance")).split()[2])
    s = np.loadtxt(project / "tb_data" / "inputs.txt")
    csim = _csim_values(project).reshape(s.shape)
    assert np.std(csim) > 2 * tol  # the output follows the input
    assert np.max(np.abs(csim - float_actions(c, s))) <= tol
    undilated = TCNController(4, 3, (1, 1, 1, 1, 1), clip=30.0)
    undilated.load_state_dict(c.state_dict())
    assert np.max(np.abs(csim - float_actions(undilated, s))) > 10 * tol  # the check tells them apart
    assert [ly.dilation for ly in ir.layers[:-1]] == [1, 2, 4, 8, 14]


def test_gru_and_pid_follow_float(projects):
    for name in ("gru16", "pid"):
        c, _, project, _ = projects[name]
        s = np.loadtxt(project / "tb_data" / "inputs.txt")
        err = np.max(np.abs(_csim_values(project).reshape(s.shape) - float_actions(c, s)))
        assert err < 0.02, (name, err)


def test_vendor_headers_build_with_werror_and_give_the_same_words(projects):
    from spill_hls.vendor import vendor_ap_types_dir

    vendor = vendor_ap_types_dir(fetch=True)
    if vendor is None:
        pytest.skip("the vendor's ap_types headers cannot be fetched (no network, no $XILINX_HLS)")
    _, _, project, _ = projects["tcn"]
    ctest = _build(project, project / "build_vendor", f"-DAP_TYPES_DIR={vendor}")
    assert ctest.returncode == 0, ctest.stdout
    own = (project / "build" / "csim_output.txt").read_text()
    assert (project / "build_vendor" / "csim_output.txt").read_text() == own


def test_ir_semantics_recorded(projects):
    _, ir, _, _ = projects["gru4"]
    cell = next(ly for ly in ir.layers if ly.op == "gru")
    assert cell.w_ih.shape == [12, 8] and cell.w_hh.shape == [12, 4]
    assert {t.function for t in ir.tables} == {"sigmoid", "tanh"}
    assert all(t.indexing == "round" and str(t.index_precision).endswith("AP_RND,AP_SAT>") for t in ir.tables)
    assert ir.output.feedback == "a_prev" and ir.output.bound == 20.0
    # exact accumulators: 2H products of weight x activation plus a bias cannot overflow
    acc = Precision.parse(cell.accum)
    assert acc.integer >= 6 + 6 + 4 and acc.frac >= 20
    assert not ir.warnings


def test_existing_folder_refused_without_force(projects, tmp_path, capsys):
    model = str(projects["pid"][2].parent / "pid.pt")
    out = tmp_path / "p"
    out.mkdir()
    (out / "mine.txt").write_text("user data")
    line = _error_line(capsys, ["convert", model, "-o", str(out)])
    assert "not a spill-hls project" in line and (out / "mine.txt").read_text() == "user data"
    line = _error_line(capsys, ["convert", model, "-o", str(out), "--force"])  # never a user's folder
    assert "not a spill-hls project" in line and (out / "mine.txt").read_text() == "user data"
    (out / "mine.txt").unlink()
    assert main(["convert", model, "-o", str(out)]) == 0  # an empty folder is fine
    assert "--force" in _error_line(capsys, ["convert", model, "-o", str(out)])
    (out / "notes.txt").write_text("inside a project")
    assert main(["convert", model, "-o", str(out), "--force"]) == 0  # the project is replaced whole,
    assert (out / "ir.json").is_file()
    assert (out / "notes.txt").read_text() == "inside a project"  # a user's file in it is kept (M8)


def _payload_with(path: Path, **changes) -> None:
    d = torch.load(path, weights_only=True)
    for k, v in changes.items():
        if k == "extra_key":
            d["state_dict"]["extra.weight"] = torch.zeros(2)
        else:
            d[k] = v
    torch.save(d, path)


def test_unsupported_models_refused_with_one_line(projects, tmp_path, capsys):
    src = projects["tcn"][2].parent
    wide = tmp_path / "wide.pt"
    shutil.copy(src / "tcn.pt", wide)
    _payload_with(
        wide, hyperparameters={"channels": 4, "kernel_size": 3, "dilations": [1, 128, 128, 128, 128]}
    )
    assert "exceeds 512" in _error_line(capsys, ["convert", str(wide), "-o", str(tmp_path / "a")])
    extra = tmp_path / "extra.pt"
    shutil.copy(src / "gru4.pt", extra)
    _payload_with(extra, extra_key=True)
    assert "extra" in _error_line(capsys, ["convert", str(extra), "-o", str(tmp_path / "b")])
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes((src / "pid.pt").read_bytes()[:100])
    _error_line(capsys, ["convert", str(corrupt), "-o", str(tmp_path / "c")])
    batch = tmp_path / "batch.pt"
    shutil.copy(src / "pid.pt", batch)
    d = torch.load(batch, weights_only=True)
    d["state_dict"]["gp"] = torch.ones(3)
    torch.save(d, batch)
    _error_line(capsys, ["convert", str(batch), "-o", str(tmp_path / "d")])
    assert not any((tmp_path / d).exists() for d in "abcd")


@pytest.mark.parametrize(
    ("yaml_text", "needle"),
    [
        ("Model: {Precison: ap_fixed<16,6>}", "unknown key 'Precison'"),
        ("Model: {Precision: ap_fixed<16>}", "ap_fixed<16>"),
        ("Model: {Precision: {wieght: ap_fixed<16,6>}}", "unknown class 'wieght'"),
        ("Model: {ReuseFactor: two}", "ReuseFactor"),
        ("Model: {ReuseFactor: true}", "ReuseFactor"),
        ("LayerName: {nosuch: {ReuseFactor: 2}}", "no such layer"),
        ("LayerName: {pid: {Precision: {table: 'ap_fixed<16,2>'}}}", "a pid layer has"),
        ("Model: {Tables: {sigmoid: {Size: 1000}}}", "power of two"),
        ("Model: [1, 2", "not valid YAML"),
    ],
)
def test_config_errors_refused_with_one_line(projects, tmp_path, capsys, yaml_text, needle):
    cfg = tmp_path / "hls.yaml"
    cfg.write_text(yaml_text + "\n")
    model = str(projects["pid"][2].parent / "pid.pt")
    line = _error_line(capsys, ["convert", model, "-o", str(tmp_path / "p"), "--config", str(cfg)])
    assert needle in line, line


def test_config_overrides_and_overflow_warning(projects, tmp_path, capsys):
    cfg = tmp_path / "hls.yaml"
    cfg.write_text(
        "Model:\n  Precision: ap_fixed<18,6,AP_RND,AP_SAT>\n  ReuseFactor: 2\n"
        "LayerName:\n  head: {Precision: {accum: 'ap_fixed<20,4>'}, ReuseFactor: 4}\n"
    )
    model = str(projects["gru4"][2].parent / "gru4.pt")
    assert (
        main(["convert", model, "-o", str(tmp_path / "p"), "--config", str(cfg), "--table-size", "512"]) == 0
    )
    assert "head: accum ap_fixed<20,4> can overflow" in capsys.readouterr().err
    ir = load_ir(tmp_path / "p")
    layers = {ly.name: ly for ly in ir.layers}
    assert layers["head"].reuse_factor == 4 and layers["cell"].reuse_factor == 2
    assert str(layers["head"].accum) == "ap_fixed<20,4>"
    assert str(ir.input_precision) == "ap_fixed<18,6,AP_RND,AP_SAT>"
    assert all(t.size == 512 for t in ir.tables)
