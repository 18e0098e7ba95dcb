"""Untrusted convert inputs (reliability review D2, D5, D6, D15): a part name cannot inject Tcl, a
tiny clock period cannot hang the estimator, YAML cannot expand without bound, and malformed
configuration files are one `error:` line, never a traceback."""

from __future__ import annotations

import shutil
import subprocess
import time

import pytest
from _cli import one_error_line, run_cli

from spill_hls.estimate.estimate import estimate
from spill_hls.ir import load_ir


@pytest.mark.parametrize(
    "part",
    [
        "xcu50-fsvh2104-2-e;exec touch PWNED",
        "xcu50-fsvh2104-2-e]",
        "xcu50 $x",
        "xcu50\nexec touch PWNED",
        "xcu50-fsvh2104-2-e}",
        "xcu50\u00e9",
    ],
)
def test_part_name_with_tcl_syntax_refused(capsys, tmp_path, part):
    """D2: the part reached build_prj.tcl raw; `;exec touch PWNED` ran in tclsh."""
    line = one_error_line(capsys, "convert", "builtin:pid", "--part", part, "-o", tmp_path / "p")
    assert "part name" in line
    cfg = tmp_path / "part.yaml"
    cfg.write_text(f"Part: {part!r}\n".replace("'", '"'))
    assert "Part" in one_error_line(capsys, "convert", "builtin:pid", "--config", cfg, "-o", tmp_path / "q")
    assert not (tmp_path / "p").exists() and not (tmp_path / "q").exists()


def test_part_is_brace_quoted_in_tcl(capsys, tmp_path):
    code, _, _ = run_cli(
        capsys, "convert", "builtin:pid", "--part", " xcu50-fsvh2104-2-e ", "-o", tmp_path / "p"
    )
    assert code == 0
    tcl = (tmp_path / "p" / "build_prj.tcl").read_text()
    assert "set part {xcu50-fsvh2104-2-e}\n" in tcl
    if shutil.which("tclsh"):  # the review's harness: Vitis commands stubbed out
        stub = (
            "foreach p {open_project set_top add_files open_solution set_part create_clock "
            "csim_design csynth_design cosim_design export_design exit} { proc $p args {} }\n"
            "set argv {}\nset argc 0\nsource build_prj.tcl\nputs $part\n"
        )
        r = subprocess.run(["tclsh"], input=stub, text=True, capture_output=True, cwd=tmp_path / "p")
        assert r.stdout.strip() == "xcu50-fsvh2104-2-e"


@pytest.mark.parametrize("clock", ["1e-300", "0.1", "0.49"])
def test_tiny_clock_period_refused(capsys, tmp_path, clock):
    """D5: a 1e-300 ns clock was accepted, and verify's estimator then looped ~1e300 times."""
    assert "clock period" in one_error_line(
        capsys, "convert", "builtin:pid", "--clock-period", clock, "-o", tmp_path / "p"
    )
    cfg = tmp_path / "c.yaml"
    cfg.write_text(f"ClockPeriod: {clock}\n")
    assert "ClockPeriod" in one_error_line(
        capsys, "convert", "builtin:pid", "--config", cfg, "-o", tmp_path / "q"
    )


def test_estimator_terminates_on_a_tampered_clock(capsys, tmp_path):
    """D5 through ir.json: the estimator counts whole cycles at once instead of looping."""
    code, _, _ = run_cli(capsys, "convert", "builtin:gru16", "-o", tmp_path / "p")
    assert code == 0
    ir = load_ir(tmp_path / "p")
    ir.target.clock_period_ns = 1e-300
    t0 = time.perf_counter()
    e = estimate(ir)
    assert time.perf_counter() - t0 < 5 and e.latency_cycles > 10**290


#: The review's 428-byte billion laughs (9 levels of 9 aliases each).
LAUGHS = (
    "Model:\n  {key}: [&l0 ["
    + ",".join(['"lol"'] * 9)
    + "], "
    + ", ".join(f"&l{i} [" + ",".join([f"*l{i - 1}"] * 9) + "]" for i in range(1, 9))
    + "]\n"
)


@pytest.mark.parametrize(
    "text",
    [
        LAUGHS.format(key="ReuseFactor"),
        LAUGHS.format(key="Precision"),
        "Model:\n  Precision: {weight: &w [a, b]}\nLayerName:\n  cell: {Precision: {weight: *w}}\n",
    ],
)
def test_yaml_aliases_refused_fast(capsys, tmp_path, text):
    """D6: 428 bytes of billion laughs took 46 s and 3.6 GB before a MemoryError traceback."""
    cfg = tmp_path / "laughs.yaml"
    cfg.write_text(text)
    t0 = time.perf_counter()
    line = one_error_line(capsys, "convert", "builtin:gru16", "--config", cfg, "-o", tmp_path / "x")
    assert time.perf_counter() - t0 < 5 and "aliases" in line and len(line) < 200


@pytest.mark.parametrize(
    "text",
    [
        "Model:\n  ReuseFactor: [" + ", ".join(["x" * 1000] * 1000) + "]\n",
        "Model:\n  ReuseFactor: " + "9" * 5000 + "\n",
        "Model:\n  Precision: {weight: [" + "1, " * 10000 + "]}\n",
        "Model:\n  Tables: {sigmoid: {Range: " + "x" * 100000 + "}}\n",
    ],
)
def test_error_messages_do_not_print_unbounded_values(capsys, tmp_path, text):
    cfg = tmp_path / "big.yaml"
    cfg.write_text(text)
    line = one_error_line(capsys, "convert", "builtin:gru16", "--config", cfg, "-o", tmp_path / "x")
    assert len(line) < 300


@pytest.mark.parametrize(
    "content, needle",
    [
        (bytes(range(256)) * 4, "UTF-8"),  # D15: UnicodeDecodeError
        (b"Model: " + b"[" * 5000 + b"]" * 5000 + b"\n", "YAML"),  # D15: RecursionError
        (b"Model:\n  Tables: {sigmoid: {Range: .inf}}\n", "Range"),  # D15: OverflowError
        (b"Model:\n  Tables: {sigmoid: {Range: .nan}}\n", "Range"),  # D15: ValueError
        (b"Model:\n  Tables: {tanh: {Range: -.inf}}\n", "Range"),
        (b"x" * (2 << 20), "MiB"),
    ],
)
def test_malformed_config_is_one_line(capsys, tmp_path, content, needle):
    cfg = tmp_path / "bad.yaml"
    cfg.write_bytes(content)
    assert needle in one_error_line(capsys, "convert", "builtin:gru16", "--config", cfg, "-o", tmp_path / "x")


def test_config_folder_refused(capsys, tmp_path):
    line = one_error_line(capsys, "convert", "builtin:pid", "--config", tmp_path, "-o", tmp_path / "x")
    assert "folder" in line


@pytest.mark.parametrize("how", ["option", "config"])
def test_pid_takes_its_reuse_factor(capsys, tmp_path, how):
    """The PID ignored --reuse-factor and LayerName.pid.ReuseFactor silently ('reuse 1')."""
    if how == "option":
        args = ["--reuse-factor", "4"]
    else:
        cfg = tmp_path / "c.yaml"
        cfg.write_text("LayerName:\n  pid: {ReuseFactor: 4}\n")
        args = ["--config", str(cfg)]
    code, out, err = run_cli(capsys, "convert", "builtin:pid", *args, "-o", tmp_path / "p")
    assert code == 0, err
    assert "reuse 4" in out
    assert "static const int reuse_factor = 4;" in (tmp_path / "p/firmware/parameters.h").read_text()
    assert load_ir(tmp_path / "p").layers[0].reuse_factor == 4


def test_a_model_converts_with_the_config_beside_it(capsys, tmp_path):
    """NAME.hls.yaml beside NAME.pt is the model's default config (CLI and Python API); --config
    replaces it; a broken one is one error line naming it."""
    from spill_hls.artifact import resolve_model_path
    from spill_hls.convert.api import convert

    model = tmp_path / "m.pt"
    shutil.copy(resolve_model_path("builtin:gru16"), model)
    (tmp_path / "m.hls.yaml").write_text('Model:\n  Precision: "ap_fixed<20,7,AP_RND,AP_SAT>"\n')
    code, out, _ = run_cli(capsys, "convert", model, "-o", tmp_path / "p")
    assert code == 0 and "config m.hls.yaml (shipped with the model" in out
    assert "h[16] ap_fixed<20,7" in out
    other = tmp_path / "o.yaml"
    other.write_text('Model:\n  Precision: "ap_fixed<18,6,AP_RND,AP_SAT>"\n')
    code, out, _ = run_cli(capsys, "convert", model, "--config", other, "-o", tmp_path / "q")
    assert code == 0 and "shipped with the model" not in out and "h[16] ap_fixed<18,6" in out
    assert str(convert(model, tmp_path / "r").tensor("h").precision).startswith("ap_fixed<20,7")
    (tmp_path / "m.hls.yaml").write_text("Model: [")
    assert "m.hls.yaml" in one_error_line(capsys, "convert", model, "-o", tmp_path / "s")


def test_builtin_gru64_ships_its_config(capsys, tmp_path):
    """builtin:gru64's resonant modes need 24 bits: its gru64.hls.yaml ships with it (in the wheel
    too) and is what `convert` takes."""
    from spill_hls.convert.api import model_hls_config

    side = model_hls_config("builtin:gru64")
    assert side is not None and side.name == "gru64.hls.yaml"
    code, out, _ = run_cli(capsys, "convert", "builtin:gru64", "-o", tmp_path / "p")
    assert code == 0 and "config gru64.hls.yaml" in out and "h[64] ap_fixed<24,8,AP_RND,AP_SAT>" in out
    assert "tanh    16384 entries over [-2, 2)" in out


def test_builtin_tcn16_reads_its_action_and_ships_its_config(capsys, tmp_path):
    """builtin:tcn16 reads [e, previous action]: both enter its first layer through clip layers in
    one precision that holds them (the action's integer bits, the error's fraction bits), and its
    tcn16.hls.yaml widens the last two layers' results (they pass 32 on some spills)."""
    code, out, _ = run_cli(capsys, "convert", "builtin:tcn16", "-o", tmp_path / "p")
    assert code == 0 and "config tcn16.hls.yaml" in out
    assert "error_in_out[1] ap_fixed<18,8,AP_RND,AP_SAT>" in out
    assert "action_in_out[1] ap_fixed<18,8,AP_RND,AP_SAT>" in out
    assert "conv7_out[16] ap_fixed<18,8,AP_RND,AP_SAT>" in out
    ir = load_ir(tmp_path / "p")
    conv0 = next(ly for ly in ir.layers if ly.name == "conv0")
    assert conv0.inputs == ["error_in_out", "action_in_out"] and conv0.c_in == 2
    assert ir.output.feedback == "a_prev"
