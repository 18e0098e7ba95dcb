"""--backend oneapi: the same IR spelled in ac_fixed, rendered as an Intel oneAPI FPGA project whose
C simulation builds with g++ against our ac_types headers and the vendor's, passes its ctest and
equals the emulator bit for bit; mixing families, a Xilinx part or an unported op is one line."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from _cli import one_error_line, run_cli
from _models import unit_gain_tcn

from spill_hls.artifact import save_model
from spill_hls.convert.api import convert
from spill_hls.convert.precision import HLSConfig, apply_overrides, config_from_dict
from spill_hls.errors import SpillHlsError
from spill_hls.fixed import O_MODES, Q_MODES
from spill_hls.ir import IR, load_ir
from spill_hls.ir.ir import for_backend
from spill_hls.ir.precision import Precision
from spill_hls.verify.check import verify_project
from spill_hls.verify.csim import compare, run_csim
from spill_hls.verify.emulator import Emulator

needs_csim = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None,
    reason="cmake and g++ are needed for the csim",
)
TCN_PRECISION = "ac_fixed<24,6,true,AC_RND,AC_SAT>"


@pytest.fixture(scope="module")
def projects(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """builtin:gru16, builtin:pid and a dilated TCN, converted with --backend oneapi by the CLI."""
    root = tmp_path_factory.mktemp("oneapi")
    save_model(root / "tcn.pt", unit_gain_tcn().eval())
    out = {}
    for name, model, extra in (
        ("gru16", "builtin:gru16", []),
        ("pid", "builtin:pid", []),
        ("observer-gru16", "builtin:observer-gru16", []),
        ("tcn", root / "tcn.pt", ["--precision", TCN_PRECISION]),
    ):
        from spill_hls.cli import main

        assert main(["convert", str(model), "--backend", "oneapi", "-o", str(root / name), *extra]) == 0
        out[name] = root / name
    return out


def _ctest(project: Path, build: Path, *cmake_args: str) -> str:
    for cmd in (
        ["cmake", "-S", str(project), "-B", str(build), *cmake_args],
        ["cmake", "--build", str(build), "-j2"],
    ):
        subprocess.run(cmd, check=True, capture_output=True)
    r = subprocess.run(["ctest", "--test-dir", str(build)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:]
    return r.stdout


def test_the_project_is_the_oneapi_layout(projects: dict[str, Path]) -> None:
    p = projects["gru16"]
    ir = load_ir(p)
    assert ir.target.backend == "oneapi" and ir.target.part == "10AS066N3F40E2SG"
    assert {q.family for q in _precisions(ir)} == {"ac"}
    assert (p / "include" / "ac_types" / "ac_fixed.h").is_file() and not (p / "include" / "ap_types").exists()
    assert not (p / "build_prj.tcl").exists()
    cmake = (p / "CMakeLists.txt").read_text()
    for target in ("fpga_emu", "report", "fpga_sim", "fpga"):
        assert re.search(rf"spill_fpga_target\({target} ", cmake), target
    assert "-fintelfpga" in cmake and "AC_TYPES_DIR" in cmake
    kernel = (p / "src" / "kernel.h").read_text()
    assert "single_task" in kernel and "SpillController controller;" in kernel
    # SYCL device code has no static variables: the state is SpillController's members
    firmware = (p / "firmware" / "controller.cpp").read_text() + (p / "firmware" / "controller.h").read_text()
    assert not re.search(r"\bstatic\b", firmware.split("class SpillController")[-1].split("};")[0])
    assert "static h_t" not in firmware and "h_t h[16];" in firmware
    assert "ac_fixed<16,6,true,AC_RND,AC_SAT>" in (p / "firmware" / "parameters.h").read_text()


def _precisions(ir: IR) -> list[Precision]:
    from spill_hls.ir.ir import all_precisions

    return all_precisions(ir)


@needs_csim
@pytest.mark.parametrize("name", ["gru16", "pid", "tcn"])
def test_the_csim_passes_its_ctest_with_both_header_sets(
    projects: dict[str, Path], name: str, tmp_path: Path
) -> None:
    from spill_hls.vendor import vendor_ac_types_dir

    assert "100% tests passed" in _ctest(projects[name], tmp_path / "own")
    vendor = vendor_ac_types_dir(fetch=True)
    if vendor is None:
        pytest.skip("the vendor's ac_types headers cannot be fetched")
    assert "100% tests passed" in _ctest(projects[name], tmp_path / "vendor", f"-DAC_TYPES_DIR={vendor}")
    if name == "gru16":  # the vendor's build gives the emulator's words too, not only within tolerance
        rng = np.random.default_rng(3)
        s = 1.0 + 0.3 * rng.standard_normal((4, 430))
        em = Emulator(projects[name], 4)
        em.reset()
        raw = np.stack([em.step(s[:, k])[1] for k in range(s.shape[1])], 1)
        assert len(np.unique(raw)) > 100
        acc = compare(raw, run_csim(tmp_path / "vendor" / "csim", s))
        assert acc.bit_exact, acc.summary()


@needs_csim
@pytest.mark.parametrize("name", ["gru16", "pid", "tcn", "observer-gru16"])
def test_verify_is_bit_exact_and_reports_the_arria10(projects: dict[str, Path], name: str) -> None:
    r = verify_project(projects[name], spills=20, csim_spills=20)
    assert r.bit is not None and r.bit.bit_exact and (r.bit.spills, r.bit.steps) == (20, 430)
    assert not r.failures, r.failures
    e = r.estimate
    assert e is not None and e["part"] == "10AS066N3F40E2SG" and e["units"]["bram"] == "M20K"
    assert e["available"]["dsp"] == 1687 and e["dsp"] >= 1
    assert "Intel part" in e["uncalibrated"]  # no Intel synthesis to calibrate against: said so


def test_the_ac_ir_computes_the_same_words_as_the_ap_one() -> None:
    """ap_fixed and ac_fixed of the same modes round and overflow alike: for_backend is exact."""
    ap = convert_ir("builtin:gru16", HLSConfig())
    ac = for_backend(ap, "oneapi")
    rng = np.random.default_rng(0)
    e1, e2 = Emulator(ap, 32), Emulator(ac, 32)
    for _ in range(200):
        s = 1.0 + 0.5 * rng.standard_normal(32)
        assert np.array_equal(e1.step(s)[1], e2.step(s)[1])
    assert for_backend(ac, "vitis").to_dict() == ap.to_dict()
    ac.source["mark"] = 1  # a copy: nothing of the first IR changes with the second
    ac.layers[0].constants()[0].raw[0] += 1
    assert "mark" not in ap.source and for_backend(ac, "vitis").to_dict() != ap.to_dict()


def test_an_unknown_backend_from_python_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(SpillHlsError, match="unknown backend 'quartus'") as exc:
        convert("builtin:pid", tmp_path / "p", HLSConfig(backend="quartus"))
    assert "\n" not in str(exc.value) and not (tmp_path / "p").exists()


def convert_ir(model: str, cfg: HLSConfig) -> IR:
    from spill_hls.convert.frontend import build_ir, load_for_convert

    controller, source, name = load_for_convert(model)
    return build_ir(controller, cfg, name, source)


def test_an_ac_configuration_converts_to_its_precisions(tmp_path: Path) -> None:
    cfg = config_from_dict(
        {
            "Model": {"Precision": "ac_fixed<18,7,true,AC_RND_CONV,AC_SAT_SYM>"},
            "LayerName": {"cell": {"Precision": {"accum": "ac_fixed<40,16,true,AC_TRN,AC_SAT>"}}},
        }
    )
    cfg.backend = "oneapi"
    ir = convert("builtin:gru16", tmp_path / "p", cfg)
    cell = next(ly for ly in ir.layers if ly.name == "cell")
    assert str(cell.accum) == "ac_fixed<40,16,true,AC_TRN,AC_SAT>"
    assert str(ir.tensor("h").precision) == "ac_fixed<18,7,true,AC_RND_CONV,AC_SAT_SYM>"


def test_precisions_translate_exactly_between_the_families() -> None:
    for q in Q_MODES:
        for o in [m for m in O_MODES if m != "AP_WRAP_SM"]:
            ap = Precision.parse(f"ap_fixed<13,4,{q},{o}>")
            ac = ap.in_family("ac")
            assert ac == Precision.parse(f"ac_fixed<13,4,true,AC_{q[3:]},AC_{o[3:]}>")
            assert ac.in_family("ap") == ap
            x = np.linspace(-10, 10, 2001)
            assert ap.quantize_raw(x) == ac.quantize_raw(x)
    for bad in ("ap_fixed<8,3,AP_RND,AP_WRAP_SM>", "ap_fixed<8,3,AP_RND,AP_SAT,2>"):
        with pytest.raises(SpillHlsError, match="ac_fixed"):
            Precision.parse(bad).in_family("ac")
    with pytest.raises(SpillHlsError, match="AC_RND_CONV_ODD"):
        Precision.parse("ac_fixed<8,3,true,AC_RND_CONV_ODD>").in_family("ap")


def test_a_mixed_family_ir_is_one_line(projects: dict[str, Path], tmp_path: Path) -> None:
    d = json.loads((projects["pid"] / "ir.json").read_text())
    d["tensors"][-1]["precision"] = "ap_fixed<18,8,AP_RND,AP_SAT>"
    (tmp_path / "ir.json").write_text(json.dumps(d))
    with pytest.raises(SpillHlsError, match="mixes ap_fixed and ac_fixed") as exc:
        load_ir(tmp_path / "ir.json")
    assert "\n" not in str(exc.value)
    d = json.loads((projects["pid"] / "ir.json").read_text())
    d["target"]["backend"] = "vitis"
    (tmp_path / "ir.json").write_text(json.dumps(d))
    with pytest.raises(SpillHlsError, match="backend vitis takes ap_fixed"):
        load_ir(tmp_path / "ir.json")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--backend", "oneapi", "--precision", "ap_fixed<16,6,AP_RND,AP_WRAP_SM>"], "no counterpart"),
        (["--backend", "oneapi", "--precision", "ap_fixed<16,6,AP_RND,AP_SAT,3>"], "no saturation bits"),
        (["--precision", "ac_fixed<16,6,true,AC_RND_CONV_ODD>"], "no counterpart in the ap_fixed"),
        (["--backend", "oneapi", "--part", "xcu50-fsvh2104-2-e"], "takes an Intel part"),
        (["--part", "10AS066N3F40E2SG"], "takes an AMD/Xilinx part"),
        (["--backend", "quartus"], "unknown backend 'quartus'"),
    ],
)
def test_bad_backend_input_is_one_line(capsys, tmp_path: Path, argv: list[str], message: str) -> None:
    line = one_error_line(capsys, "convert", "builtin:pid", "-o", tmp_path / "p", *argv)
    assert message in line
    assert not (tmp_path / "p").exists()


def test_a_configuration_of_the_other_family_is_spelled_in_the_backends(tmp_path: Path) -> None:
    """An autotuned (ap_fixed) configuration serves the oneAPI backend too, word for word."""
    ap = convert("builtin:pid", tmp_path / "v", apply_overrides(HLSConfig(), "ap_fixed<14,5,AP_RND,AP_SAT>"))
    ac = convert(
        "builtin:pid",
        tmp_path / "o",
        apply_overrides(HLSConfig(), "ap_fixed<14,5,AP_RND,AP_SAT>", backend="oneapi"),
    )
    assert str(ac.input_precision) == "ac_fixed<14,5,true,AC_RND,AC_SAT>"
    back = for_backend(ac, "vitis")  # its part and so its reuse factors stay the Arria 10's
    assert [str(p) for p in _precisions(back)] == [str(p) for p in _precisions(ap)]
    assert [c.raw for ly in back.layers for c in ly.constants()] == [
        c.raw for ly in ap.layers for c in ly.constants()
    ]


def test_a_mixed_family_configuration_is_one_line(capsys, tmp_path: Path) -> None:
    cfg = tmp_path / "mixed.yaml"
    cfg.write_text(
        "Model:\n  Precision: ac_fixed<16,6>\n"
        "LayerName:\n  cell:\n    Precision:\n      accum: ap_fixed<40,16>\n"
    )
    line = one_error_line(
        capsys, "convert", "builtin:gru16", "--backend", "oneapi", "--config", cfg, "-o", tmp_path / "p"
    )
    assert "mixes ap_fixed and ac_fixed" in line


def test_the_observers_float_state_is_a_member(projects: dict[str, Path]) -> None:
    """The observer op's own state is declared by its template: a member of SpillController here
    (a static of the top function for Vitis), so the SYCL kernel holds it too."""
    h = (projects["observer-gru16"] / "firmware" / "controller.h").read_text()
    assert "spill_obs::State<spill::observer_consts> observer_state;" in h
    assert "static" not in (projects["observer-gru16"] / "firmware" / "controller.cpp").read_text()


def test_the_default_backend_is_vitis(capsys, tmp_path: Path) -> None:
    code, out, _ = run_cli(capsys, "convert", "builtin:pid", "-o", tmp_path / "v")
    assert code == 0 and "xcu50" in out and (tmp_path / "v" / "build_prj.tcl").is_file()


def test_an_agilex7_part_is_estimated_against_its_own_totals(tmp_path: Path) -> None:
    from spill_hls.estimate.estimate import estimate, format_estimate

    cfg = apply_overrides(HLSConfig(), part="AGFB014R24B2E2V", backend="oneapi")
    est = estimate(convert("builtin:gru16", tmp_path / "p", cfg))
    assert est.part == "AGFB014R24B2E2V" and est.family == "Agilex 7"
    assert est.available["dsp"] == 4510 and est.available["bram"] == 7110
    assert "Intel part" in est.uncalibrated
    text = format_estimate(est)  # no error bands: they are Vitis reports' only
    assert "error, median" not in text and "no public Intel synthesis report" in text
