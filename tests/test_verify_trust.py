"""verify never certifies the wrong design (reliability review of 2026-12-25, H1, H2, M1, M2, M3
and the GRU's silently defaulted fields): the compared csim is linked by verify itself from the
project's sources, never through a link and never without a time limit; ir.json must be the
conversion of its model.pt; the SDF tolerance holds both ways; the budget is the loop's."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from _cli import one_error_line, run_cli, without_progress

from spill_hls.artifact import resolve_model_path
from spill_hls.convert.api import convert
from spill_hls.estimate.estimate import estimate
from spill_hls.ir import load_ir
from spill_hls.verify.check import VerifyResult

needs_csim = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None, reason="cmake and g++ build the csim"
)


@pytest.fixture(scope="module")
def projects(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("trust")
    for name in ("pid", "gru16"):
        convert(f"builtin:{name}", root / name)
    return {name: root / name for name in ("pid", "gru16")}


def _copy(project: Path, dest: Path) -> Path:
    shutil.copytree(project, dest, symlinks=True)
    return dest


def _edit_ir(project: Path, dest: Path, edit) -> Path:
    p = _copy(project, dest)
    d = json.loads((p / "ir.json").read_text())
    edit(d)
    (p / "ir.json").write_text(json.dumps(d))
    return p


@needs_csim
def test_h1_a_csim_left_in_build_is_never_the_one_compared(capsys, projects, tmp_path):
    """H1: an edited weights.h older than PROJECT/build/csim (what cp -p, rsync -a or an unpacked
    archive leave) was not rebuilt by make: verify said PASS, "every raw word equal"."""
    p = _copy(projects["pid"], tmp_path / "p")
    subprocess.run(["cmake", "-S", p, "-B", p / "build"], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", p / "build", "--target", "csim"], check=True, capture_output=True)
    weights = p / "firmware" / "weights.h"
    text = weights.read_text()
    assert "    0, 358, 205," in text  # the PID's gains: Kp 0 -> 0.29 in the csim only
    weights.write_text(text.replace("    0, 358, 205,", "    300, 358, 205,"))
    os.utime(weights, (978307200, 978307200))  # 2001-01-01, older than the binary
    code, out, err = run_cli(capsys, "verify", p, "--spills", "3", "--csim-spills", "3")
    assert code == 1 and "NOT bit-exact" in out and "FAIL" in out, out + err


def test_m2_links_are_refused_in_one_line(capsys, projects, tmp_path):
    """M2: a `build` link made verify configure the project into the link's target (its Makefile
    overwritten, its CMakeCache.txt and CMakeFiles/ deleted); a linked project or source likewise."""
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "Makefile").write_text("all: ; echo my own makefile\n")
    p = _copy(projects["pid"], tmp_path / "p")
    shutil.rmtree(p / "build", ignore_errors=True)
    (p / "build").symlink_to(victim)
    assert "build folder is a symbolic link" in one_error_line(capsys, "verify", p, "--spills", "2")
    assert sorted(os.listdir(victim)) == ["Makefile"] and "my own" in (victim / "Makefile").read_text()
    link = tmp_path / "link"
    link.symlink_to(projects["pid"])
    assert "project folder is a symbolic link" in one_error_line(capsys, "verify", link, "--spills", "2")
    q = _copy(projects["pid"], tmp_path / "q")
    (q / "firmware" / "weights.h").unlink()
    (q / "firmware" / "weights.h").symlink_to(projects["pid"] / "firmware" / "weights.h")
    line = one_error_line(capsys, "verify", q, "--spills", "2", "--csim-spills", "1")
    assert "weights.h: a symbolic link among the project's sources" in line


@needs_csim
def test_m3_the_csim_run_and_its_build_have_time_limits(capsys, projects, tmp_path, monkeypatch):
    """M3: a testbench that never returns (or a CMakeLists.txt that never finishes) hung verify."""
    import spill_hls.verify.csim as csim

    monkeypatch.setattr(csim, "RUN_TIMEOUT_S", 1.0)
    monkeypatch.setattr(csim, "RUN_TIMEOUT_PER_TICK_S", 0.0)
    p = _copy(projects["pid"], tmp_path / "hang")
    tb = p / "tb" / "testbench.cpp"
    head = "int main(int argc, char** argv) {"
    assert head in tb.read_text()
    tb.write_text(tb.read_text().replace(head, head + " for (;;) {}"))
    line = one_error_line(capsys, "verify", p, "--spills", "1", "--csim-spills", "1")
    assert "csim (run) did not finish within 1 s" in line
    monkeypatch.setattr(csim, "CONFIGURE_TIMEOUT_S", 1.0)
    q = _copy(projects["pid"], tmp_path / "slow")
    with open(q / "CMakeLists.txt", "a") as f:
        f.write('execute_process(COMMAND "${CMAKE_COMMAND}" -E sleep 60)\n')
    line = one_error_line(capsys, "verify", q, "--spills", "1", "--csim-spills", "1")
    assert "csim build (cmake configure) did not finish within 1 s" in line


def test_h2_a_design_that_is_not_its_models_conversion_is_refused(capsys, projects, tmp_path):
    """H2: a GRU-16 design beside a PID's model.pt (its sha256 recomputed, or removed) verified
    PASS with "SDF loss -0.112"; an edited constant is refused too, each naming the difference."""
    g = _copy(projects["gru16"], tmp_path / "g")
    shutil.copyfile(resolve_model_path("builtin:pid"), g / "model.pt")
    digest = hashlib.sha256((g / "model.pt").read_bytes()).hexdigest()

    def rehash(d):
        d["source"]["sha256"] = digest

    for name, edit in (("rehashed", rehash), ("unhashed", lambda d: d["source"].pop("sha256"))):
        line = one_error_line(capsys, "verify", _edit_ir(g, tmp_path / name, edit), "--spills", "2")
        assert "is not the conversion of its model: kind is 'gru', converting the model gives 'pid'" in line

    def gain(d):
        d["layers"][0]["gains"]["raw"][0] += 37

    p = _edit_ir(projects["pid"], tmp_path / "gain", gain)
    line = one_error_line(capsys, "verify", p, "--spills", "2")
    assert "layers[0].gains.raw[0] is 37, converting the model gives 0" in line
    for name, edit, where in (
        ("clock", lambda d: d["target"].update(clock_period_ns=4.0), "target.clock_period_ns"),
        ("warn", lambda d: d["warnings"].append("PASS"), "warnings (length)"),
        ("kind", lambda d: d["source"].update(kind="tcn"), "source.kind"),
    ):
        p = _edit_ir(projects["pid"], tmp_path / name, edit)
        line = one_error_line(capsys, "verify", p, "--spills", "2")
        assert f"conversion of its model: {where} is" in line, line


def test_h2_an_ir_without_its_conversion_record_is_refused(capsys, projects, tmp_path):
    """H2: verify converts again with the configuration ir.json records; none recorded, one line."""
    p = _edit_ir(projects["pid"], tmp_path / "old", lambda d: d["source"].pop("config"))
    assert "records no conversion configuration" in one_error_line(capsys, "verify", p, "--spills", "2")


def test_h2_the_recorded_configuration_reads_back_equal(projects):
    """H2: what ir.json records of a configuration is read back to an equal one."""
    from spill_hls.convert.precision import config_from_dict, config_from_record, config_record

    for d in (
        None,
        {"Model": {"Precision": "ap_fixed<18,8>", "ReuseFactor": 4, "LatencyTargetUs": 3.5}},
        {
            "Model": {"Precision": {"weight": "ap_fixed<12,4>"}, "RecurrentReuseFactor": 2},
            "LayerName": {"cell": {"Precision": {"accum": "ap_fixed<40,16>"}, "ReuseFactor": 8}},
            "Part": "xc7z020clg400-1",
            "ClockPeriod": 4,
        },
    ):
        cfg = config_from_dict(d)
        assert config_from_record(json.loads(json.dumps(config_record(cfg)))) == cfg
    assert load_ir(projects["gru16"]).source["config"]["hls"]["Part"] == "xcu50-fsvh2104-2-e"


def _result(sdf_float: float, sdf_fixed: float) -> VerifyResult:
    z = np.zeros((4, 3))
    return VerifyResult(
        "p", "x", 4, 0.005, np.full(4, sdf_float), np.full(4, sdf_fixed), z, z, z, z, {}, None
    )


def test_h2_the_sdf_tolerance_holds_both_ways():
    """H2: a fixed design far better than its float model passed (the test was one-sided)."""
    assert _result(0.68, 0.68 - 0.004).failures == [] and _result(0.68, 0.68 + 0.004).failures == []
    assert "exceeds the tolerance" in _result(0.80, 0.68).failures[0]
    assert "beats its float model by more than the tolerance" in _result(0.68, 0.80).failures[0]


def test_m1_the_budget_is_the_loops_tick(capsys, projects, tmp_path):
    """M1: ir.json's `tick_us` was the latency budget (1e300 turned a FAIL into PASS), and its
    target part was estimated, whatever part the project was converted for."""
    p = _edit_ir(projects["pid"], tmp_path / "tick", lambda d: d["target"].update(tick_us=1e300))
    assert "tick_us 1e+300: the loop's tick is 100 us" in one_error_line(capsys, "verify", p)
    ir = load_ir(projects["pid"])
    forged = replace(ir, target=replace(ir.target, tick_us=1e300))  # past the loader's check
    assert estimate(forged).budget_us == 100.0
    p = _edit_ir(
        projects["pid"], tmp_path / "part", lambda d: d["target"].update(part="xcvu9p-flga2104-2L-e")
    )
    line = one_error_line(capsys, "verify", p, "--spills", "2")
    assert "target.part is 'xcvu9p-flga2104-2L-e', converting the model gives 'xcu50-fsvh2104-2-e'" in line


@needs_csim
def test_m12_a_failed_configure_does_not_stick(capsys, projects, tmp_path, monkeypatch):
    """M12: after one configure without a working compiler, every later verify of the project
    failed (a CMakeCache.txt without a build system was taken as configured)."""
    p = _copy(projects["pid"], tmp_path / "p")
    monkeypatch.setenv("CXX", str(tmp_path / "no-such-g++"))
    code, _, err = run_cli(capsys, "verify", p, "--spills", "1", "--csim-spills", "1")
    assert code == 2 and without_progress(err).startswith("error: csim build failed (cmake configure"), err
    monkeypatch.delenv("CXX")
    code, out, err = run_cli(capsys, "verify", p, "--spills", "1", "--csim-spills", "1")
    assert code == 0 and "bit-exact" in out, err


def test_m1_the_synthesis_target_is_the_one_verified(capsys, projects, tmp_path):
    """M1: with ir.json's target part (and its recorded configuration) swapped, verify estimated
    resources on a part other than the one build_prj.tcl synthesises for."""
    part = "xcvu9p-flga2104-2L-e"

    def swap(d):
        d["target"]["part"] = part
        if "config" in d["source"]:  # the recorded configuration too, so the conversion check passes
            d["source"]["config"]["hls"]["Part"] = part

    p = _edit_ir(projects["pid"], tmp_path / "swap", swap)
    line = one_error_line(capsys, "verify", p, "--spills", "2", "--csim-spills", "0")
    assert "build_prj.tcl is not what ir.json renders" in line
    q = _copy(projects["pid"], tmp_path / "rf")
    params = q / "firmware" / "parameters.h"
    text = params.read_text()
    assert "reuse_factor = 1;" in text
    params.write_text(text.replace("reuse_factor = 1;", "reuse_factor = 2;", 1))
    line = one_error_line(capsys, "verify", q, "--spills", "2", "--csim-spills", "0")
    assert "parameters.h is not what ir.json renders" in line
