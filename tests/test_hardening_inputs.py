"""Bounded work and validated input (issue 31, reliability review 2026-12-25: M4-M6, M13-M15,
L1-L6, L8, L10, L16, L18): every test names its defect and failed before its fix."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pytest
import torch
from _cli import one_error_line

from spill_hls.artifact import builtin_models, read_artifact
from spill_hls.errors import SpillHlsError
from spill_hls.ir import IR, load_ir


@pytest.fixture(scope="module")
def projects(tmp_path_factory):
    """Converted projects of builtin:pid and builtin:gru16."""
    root = tmp_path_factory.mktemp("hardening")
    from spill_hls.cli import main

    for name in ("gru16", "pid"):
        assert main(["convert", f"builtin:{name}", "-o", str(root / name)]) == 0
    return root


def _ir_dict(projects: Path, name: str = "gru16") -> dict:
    return json.loads((projects / name / "ir.json").read_text())


def _builtin(name: str) -> dict:
    return torch.load(builtin_models()[name], weights_only=True)


def _saved(tmp_path: Path, payload: dict, name: str = "m.pt") -> Path:
    torch.save(payload, tmp_path / name)
    return tmp_path / name


# ----- model files
def test_m4_stride0_view_refused(capsys, tmp_path):
    """M4: a 3 KB model.pt with a stride-0 view of 2^24 elements is refused before any value is
    touched (2^30 took 7.5 GB and 16 s before the one-line refusal)."""
    p = _builtin("pid")
    p["state_dict"]["gp"] = torch.zeros(1).expand(2**24)
    path = _saved(tmp_path, p, "view.pt")
    assert path.stat().st_size < 10_000
    with pytest.raises(SpillHlsError, match="overlapping view"):
        read_artifact(path)
    t0 = time.perf_counter()
    line = one_error_line(capsys, "evaluate", path, "--spills", "1")
    assert "overlapping view" in line and time.perf_counter() - t0 < 5


def test_l3_meta_device_tensor_refused(capsys, tmp_path):
    """L3: a tensor on the meta device was a traceback (Tensor.item() on meta tensors)."""
    p = _builtin("pid")
    p["state_dict"]["gp"] = torch.zeros(1, device="meta")
    path = _saved(tmp_path, p, "meta.pt")
    assert "meta device" in one_error_line(capsys, "evaluate", path, "--spills", "1")
    assert "meta device" in one_error_line(capsys, "convert", path, "-o", tmp_path / "proj")


# ----- ir.json
def test_m5_total_tensor_size_bounded(projects):
    """M5: 2,000 extra state tensors of 2^20 words each (a 291 KB ir.json) OOM-killed verify at
    23 GB; each tensor was within its own bound, their sum was not bounded."""
    d = _ir_dict(projects)
    d["tensors"] += [
        {"name": f"x{i}", "size": 2**20, "precision": "ap_fixed<16,6>", "role": "state"} for i in range(2000)
    ]
    with pytest.raises(SpillHlsError, match="words together"):
        IR.from_dict(d)


def test_m5_unused_tensor_refused(projects):
    """M5: a tensor no layer reads or writes (within the total bound) is refused, not allocated."""
    d = _ir_dict(projects)
    d["tensors"].append({"name": "spare", "size": 1000, "precision": "ap_fixed<16,6>", "role": "state"})
    with pytest.raises(SpillHlsError, match="'spare' is used by no layer"):
        IR.from_dict(d)


def test_m5_emulator_batch_bounded_by_memory(projects, monkeypatch):
    """M5: the emulator's allocation (batch x words) is checked against the machine before it is
    made, so a batch the machine cannot hold is one line, not the OOM killer."""
    from spill_hls import memory
    from spill_hls.verify.emulator import Emulator

    ir = load_ir(projects / "gru16")
    monkeypatch.setattr(memory, "physical_bytes", lambda: 1 << 20)
    with pytest.raises(SpillHlsError, match="GiB"):
        Emulator(ir, 10_000)
    monkeypatch.undo()
    assert Emulator(ir, 2).batch == 2


def _copy_project(projects: Path, tmp_path: Path, name: str = "pid") -> Path:
    import shutil

    dest = tmp_path / name
    shutil.copytree(projects / name, dest, symlinks=True)
    return dest


#: artifact.MAX_MODEL_FILE_BYTES and ir.MAX_IR_BYTES, spelled out so the tests ran before the fix.
MODEL_FILE_LIMIT = (256 + 16) << 20
IR_LIMIT = 512 << 20


def test_m6_limits_are_the_modules():
    from spill_hls.artifact import MAX_MODEL_FILE_BYTES
    from spill_hls.ir.ir import MAX_IR_BYTES

    assert (MAX_MODEL_FILE_BYTES, MAX_IR_BYTES) == (MODEL_FILE_LIMIT, IR_LIMIT)


def test_m6_sparse_model_file_refused_by_size(capsys, projects, tmp_path):
    """M6: verify hashed the whole model.pt before any bound (a 2 GB sparse file: 2.33 GB RSS, then
    "sha256 differs"); now its size is checked with stat and the hash is read in chunks."""
    p = _copy_project(projects, tmp_path)
    (p / "model.pt").unlink()
    with open(p / "model.pt", "wb") as f:
        f.truncate(MODEL_FILE_LIMIT + 1)
    line = one_error_line(capsys, "verify", p, "--spills", "1", "--csim-spills", "0")
    assert "more than a model file holds" in line


def test_m6_ir_json_dev_zero_and_oversized_refused(capsys, projects, tmp_path):
    """M6: ir.json as a link to /dev/zero was read until memory ran out; a huge ir.json was read
    whole. Both are refused before reading: not a regular file / larger than MAX_IR_BYTES."""
    p = _copy_project(projects, tmp_path)
    (p / "ir.json").unlink()
    (p / "ir.json").symlink_to("/dev/zero")
    assert "not a regular file" in one_error_line(capsys, "verify", p, "--spills", "1", "--csim-spills", "0")
    (p / "ir.json").unlink()
    with open(p / "ir.json", "wb") as f:
        f.write(b"{")
        f.truncate(IR_LIMIT + 1)
    with pytest.raises(SpillHlsError, match="more than an IR file holds"):
        load_ir(p)


# ----- bounded runs
def test_m15_simulate_runs_large_spill_counts_in_chunks(capsys, monkeypatch, tmp_path):
    """M15: `simulate --spills 100000` ran every spill at once (0.97 MB a spill for
    observer-adaptive-lines: about 97 GB, the OOM killer). Spills now run CHUNK at a time; the
    summary and the spill log cover all of them."""
    from _cli import run_cli

    import spill_hls.loop
    from spill_hls.cli import simulate
    from spill_hls.spill_log import read_log

    code, whole, _ = run_cli(capsys, "simulate", "--spills", "7", "--controller", "builtin:pid", "--json")
    assert code == 0
    batches = []
    real = spill_hls.loop.run_loop

    def spy(controller, spills, model, *a, **k):
        batches.append(len(spills.seeds))
        return real(controller, spills, model, *a, **k)

    monkeypatch.setattr(simulate, "CHUNK", 3, raising=False)
    monkeypatch.setattr(spill_hls.loop, "run_loop", spy)
    log = tmp_path / "s.h5"
    code, chunked, _ = run_cli(
        capsys, "simulate", "--spills", "7", "--controller", "builtin:pid", "--json", "--record", log
    )
    assert code == 0 and batches and max(batches) <= 3 and sum(batches) == 7
    a, b = json.loads(whole), json.loads(chunked)
    assert a["sdf_mean"] == pytest.approx(b["sdf_mean"], abs=1e-5)
    assert (a["sdf_min"], a["sdf_max"]) == pytest.approx((b["sdf_min"], b["sdf_max"]), abs=1e-5)
    assert len(read_log(log).spills) == 7


def _nan_head(tmp_path: Path) -> Path:
    """gru16 with finite head weights that overflow float32: its actions are NaN."""
    p = _builtin("gru16")
    p["state_dict"]["head.weight"] = torch.tensor([[3e38 if i % 2 == 0 else -3e38 for i in range(16)]])
    return _saved(tmp_path, p, "nanhead.pt")


def test_m14_evaluate_refuses_nan_actions(capsys, tmp_path):
    """M14: `evaluate --json` printed `"sdf_mean": NaN` (not JSON) with rc 0."""
    line = one_error_line(capsys, "evaluate", _nan_head(tmp_path), "--spills", "3", "--json")
    assert "not finite" in line


def test_m14_verify_fails_nan_actions(capsys, tmp_path):
    """M14: verify of a design whose float model's actions are NaN was a traceback (report JSON
    with NaN), and verify_project's failures were empty (NaN > tolerance is False)."""
    from _cli import run_cli

    from spill_hls.verify.check import verify_project

    proj = tmp_path / "nh"
    code, _, err = run_cli(capsys, "convert", _nan_head(tmp_path), "-o", proj)
    assert code == 0, err
    failures = verify_project(proj, 3, csim_spills=0).failures
    assert any("not finite" in f for f in failures), failures
    code, out, err = run_cli(capsys, "verify", proj, "--spills", "3", "--csim-spills", "0", "--json")
    assert code == 1, err[-2000:]
    doc = json.loads(out)
    assert doc["passed"] is False and doc["sdf_float_mean"] is None
    assert json.loads((proj / "verify_report.json").read_text())["passed"] is False


# ----- YAML configurations
@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (
            "Model:\n  Precision: ap_fixed<24,8,AP_RND,AP_SAT>\nModel:\n  ReuseFactor: 4\n",
            "'Model', at line 3",
        ),
        (
            "Model:\n  Precision: ap_fixed<24,8,AP_RND,AP_SAT>\n  Precision: ap_fixed<8,4>\n",
            "'Precision', at line 3",
        ),
        ("LayerName:\n  gru:\n    ReuseFactor: 2\n    ReuseFactor: 4\n", "'ReuseFactor', at line 4"),
    ],
)
def test_m13_duplicate_yaml_keys_refused_with_line(capsys, tmp_path, text, needle):
    """M13: a repeated key was taken silently (the last one won: a whole precision block vanished)."""
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    line = one_error_line(capsys, "convert", "builtin:pid", "--config", cfg, "-o", tmp_path / "p")
    assert "duplicate key" in line and needle in line
    assert not (tmp_path / "p").exists()


@pytest.mark.parametrize(
    "text",
    [
        "ClockPeriod: 4:10\n",  # base 60: 250 ns
        "Model:\n  ReuseFactor: 010\n",  # octal: 8
        "Model:\n  ReuseFactor: 0x10\n",
        "Model:\n  ReuseFactor: 0b11\n",
        "Model:\n  ReuseFactor: 1_000\n",
        "ClockPeriod: 1_0.5\n",
    ],
)
def test_l5_yaml11_number_coercions_refused(tmp_path, text):
    """L5: YAML 1.1 read 4:10 as 250, 010 as 8, 0x10 as 16, 0b11 as 3 and 1_000 as 1000."""
    from spill_hls.convert.yaml_input import read_yaml

    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    with pytest.raises(SpillHlsError, match="not plain decimal .* at line"):
        read_yaml(cfg)


@pytest.mark.parametrize(
    "text", ["Model: 0\n", "Model: false\n", "Model: []\n", "LayerName: 0\n", "Model:\n  Tables: 0\n"]
)
def test_l5_falsy_sections_are_not_mappings(tmp_path, text):
    """L5: `Model: 0`, `false`, `[]` and `LayerName: 0` were read as empty sections."""
    from spill_hls.convert.precision import config_from_dict
    from spill_hls.convert.yaml_input import read_yaml

    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    with pytest.raises(SpillHlsError, match="must be a mapping"):
        config_from_dict(read_yaml(cfg))


def test_l5_plain_numbers_and_empty_sections_still_read(tmp_path):
    """L5's fix keeps decimal numbers, signs, exponents and `Model:` left empty."""
    from spill_hls.convert.precision import config_from_dict
    from spill_hls.convert.yaml_input import read_yaml

    cfg = tmp_path / "c.yaml"
    cfg.write_text("Model:\n  ReuseFactor: +4\nClockPeriod: 2.5e+0\nLayerName:\n")
    c = config_from_dict(read_yaml(cfg))
    assert (c.reuse_factor, c.clock_period_ns, c.layers) == (4, 2.5, {})


# ----- train arguments
def test_l16_hypotheses_repeated_field_refused(capsys, tmp_path):
    """L16: `--hypotheses "latency=0 latency=1"` saved latency [1] (the last one won)."""
    out = tmp_path / "a.pt"
    line = one_error_line(
        capsys, "train", "observer", "--hypotheses", "latency=0 latency=1", "--rounds", "0",
        "--train-spills", "2", "-o", out,
    )  # fmt: skip
    assert "'latency' given twice" in line and not out.exists()


def test_l1_randomize_invalid_machine_refused_before_training(capsys, tmp_path):
    """L1: `--randomize 'latency=0|1'` was a ValueError traceback once training built the machines."""
    t0 = time.perf_counter()
    line = one_error_line(
        capsys, "train", "gru", "--randomize", "latency=0|1", "--train-spills", "8", "--steps", "1",
        "-o", tmp_path / "b.pt",
    )  # fmt: skip
    assert "--randomize" in line and "latency" in line and time.perf_counter() - t0 < 10


@pytest.mark.parametrize("lr", ["1e300", "11"])
def test_l2_train_lr_bounded(capsys, tmp_path, lr):
    """L2: `train gru --lr 1e300` was a RuntimeError traceback after the first Adam step."""
    line = one_error_line(
        capsys, "train", "gru", "--lr", lr, "--train-spills", "2", "--steps", "1", "-o", tmp_path / "x.pt"
    )
    assert "--lr must be in (0, 10]" in line


# ----- environment
def test_l4_thread_variables_parsed_and_clamped(capsys, monkeypatch, tmp_path):
    """L4: SPILL_HLS_THREADS=abc was a ValueError traceback, =100000 a segfault (libgomp), and
    SPILL_HLS_KERNEL_THREADS=-3x a traceback: now one line, or clamped to the CPUs available."""
    monkeypatch.setenv("SPILL_HLS_THREADS", "abc")
    line = one_error_line(capsys, "train", "pid-grid", "--train-spills", "2", "-o", tmp_path / "a.pt")
    assert "SPILL_HLS_THREADS" in line and "'abc'" in line
    from spill_hls.training.common import available_cpus, kernel_threads, tune_threads

    try:
        monkeypatch.setenv("SPILL_HLS_THREADS", "100000")
        assert tune_threads() <= available_cpus()
    finally:
        torch.set_num_threads(1)
    monkeypatch.setenv("SPILL_HLS_KERNEL_THREADS", "-3x")
    with pytest.raises(SpillHlsError, match="SPILL_HLS_KERNEL_THREADS"):
        kernel_threads()
    monkeypatch.setenv("SPILL_HLS_KERNEL_THREADS", "100000")
    assert kernel_threads() == available_cpus()


# ----- parts
@pytest.mark.parametrize(
    "part", ["xcu50-fsvh2104-2-e-garbage", "xcu50", "xcvu9p-flga2104-1-e", "xczu9eg-ffvb1156-2-e;x"]
)
def test_l6_part_is_a_known_full_part_number(capsys, tmp_path, part):
    """L6: `--part` matched by prefix: any suffix went into build_prj.tcl and was estimated as
    another part (`xcu50` alone, a -1 speed grade as -2)."""
    line = one_error_line(capsys, "convert", "builtin:pid", "--part", part, "-o", tmp_path / "p")
    assert "part" in line and not (tmp_path / "p").exists()


def test_l6_part_written_as_the_vendor_spells_it(capsys, tmp_path):
    """L6: a known part in another case is accepted and written in its canonical spelling."""
    from _cli import run_cli

    code, _, err = run_cli(
        capsys, "convert", "builtin:pid", "--part", "XCVU9P-FLGA2104-2L-E", "-o", tmp_path / "p"
    )
    assert code == 0, err
    assert "set part {xcvu9p-flga2104-2L-e}" in (tmp_path / "p" / "build_prj.tcl").read_text()
    assert load_ir(tmp_path / "p").target.part == "xcvu9p-flga2104-2L-e"


# ----- messages
def test_l8_error_lines_do_not_echo_unbounded_input(capsys, tmp_path):
    """L8: a 900 KB precision in a YAML config gave a 900,112-byte error line, a 70 KB mode list
    70,061 characters, and a reference spill at 1e300 ms a 300-digit bin count."""
    from spill_hls.ir.precision import Precision
    from spill_hls.sim.reference import load_reference

    cfg = tmp_path / "c.yaml"
    cfg.write_text("Model:\n  Precision: ap_fixed<16," + "6" * 900_000 + ">\n")
    line = one_error_line(capsys, "convert", "builtin:pid", "--config", cfg, "-o", tmp_path / "p")
    assert len(line) < 400, len(line)
    for text in (
        "ap_fixed<16,6," + "AP_RND" * 12_000 + ">",
        "x" * 100_000,
        "ap_fixed<16,6,AP_RND,AP_SAT," + "9" * 10**4 + ">",
    ):
        with pytest.raises(SpillHlsError) as e:
            Precision.parse(text)
        assert len(str(e.value)) < 400, len(str(e.value))
    ref = tmp_path / "ref.txt"
    ref.write_text("0 1\n1e300 2\n")
    with pytest.raises(ValueError) as e:
        load_reference(ref)
    assert len(str(e.value)) < 200 + len(str(ref)) and "bins" in str(e.value)


# ----- the Python API with non-finite values
def test_l10_envs_refuse_nan_actions():
    """L10: `env.step([nan])` made every later observation, reward and info["sdf"] NaN (np.clip
    keeps NaN); inf is still clipped (held)."""
    import gymnasium as gym
    import numpy as np

    from spill_hls.envs.vector_env import SpillVectorEnv

    env = gym.make("spill_hls/Spill-v0")
    env.reset(seed=1)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan], dtype=np.float32))
    obs, reward, *_ = env.step(np.array([np.inf], dtype=np.float32))
    assert np.isfinite(obs).all() and np.isfinite(reward)
    venv = SpillVectorEnv(num_envs=2)
    venv.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="NaN"):
        venv.step(np.array([0.0, np.nan]))


@pytest.mark.parametrize("name", ["gru16", "tcn16", "observer"])
def test_l10_one_nonfinite_sample_does_not_poison_a_torch_controller(name):
    """L10: one inf (or NaN) sample made the action of gru16, tcn16 and the observers NaN for all
    380 following ticks; the PID recovered after one."""
    from spill_hls.artifact import load_model

    c = load_model(f"builtin:{name}")
    for bad in (float("inf"), float("nan"), float("-inf")):
        with torch.no_grad():
            c.reset_state(1, torch.device("cpu"), torch.float32)
            actions = []
            for t in range(60):
                s = torch.full((1,), bad if t == 20 else 1.0)
                actions.append(float(c.step(s)))
        assert all(map(math.isfinite, actions[21:])), (name, bad, actions[21:25])


# ----- a model's own machine
def test_l18_observer_cycles_bounded_in_convert(capsys, tmp_path):
    """L18: an observer whose SpillConfig has 1,000,000 cycles (a valid SpillConfig) made convert
    compute test vectors over the whole spill: killed at 60 s, about 2,300x a normal convert."""
    p = _builtin("observer")
    p["hyperparameters"]["config"]["cycles"] = 1_000_000
    path = _saved(tmp_path, p, "obs_cycles1e6.pt")
    t0 = time.perf_counter()
    line = one_error_line(capsys, "convert", path, "-o", tmp_path / "x")
    assert "1000000 control cycles" in line and time.perf_counter() - t0 < 30
    assert not (tmp_path / "x").exists()


# ----- reproducible figures
def test_verify_says_what_is_reproducible_and_a_rerun_is_bit_identical(projects):
    """Issue 31 (reproducible figures): verify's output says what is bit-identical (emulator vs
    csim, a rerun on one machine) and what varies across CPUs; a rerun here repeats every figure."""
    from spill_hls.verify.check import verify_project
    from spill_hls.verify.report import summary_lines

    a, b = (verify_project(projects / "pid", 3, csim_spills=0) for _ in range(2))
    assert a.summary() == b.summary()
    assert a.sdf_float.tobytes() == b.sdf_float.tobytes() and a.sdf_fixed.tobytes() == b.sdf_fixed.tobytes()
    line = next(ln for ln in summary_lines(a) if ln.strip().startswith("reproducible:"))
    assert "emulator vs csim" in line and "rerun" in line and "across CPUs" in line
