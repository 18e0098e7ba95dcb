"""An observer design reloaded with another machine's run-time constants (issue 29, part 3).

Small configurations (80 cycles, 4 harmonics, 3 mains hypotheses): one project converted with
the default queue (latency <= 4) and 2 extra-line slots, constants written for a machine with
latency 3 and one extra line, the emulator against the csim reading the same file; files of
another version, shape or project, or truncated, refused in one line by `constants --check`,
`verify` and the testbench; unused slots and a deeper queue change no action word.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch
from _cli import one_error_line, run_cli

from spill_hls.artifact import save_model
from spill_hls.controllers.observer import HarmonicObserver, ObserverParams
from spill_hls.convert.api import convert
from spill_hls.convert.precision import HLSConfig
from spill_hls.hls.constants import HEADER_WORDS, observer_op, read_constants
from spill_hls.ir import load_ir
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.verify.check import verify_project
from spill_hls.verify.csim import build_csim, compare, run_csim
from spill_hls.verify.emulator import EmulatedController, Emulator

needs_csim = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None, reason="cmake and g++ build the csim"
)

CONFIG = SpillConfig(cycles=80, harmonics=(60.0, 180.0, 300.0, 540.0), latency=2)
PARAMS = ObserverParams(bank=3)
#: the machine of the reload: one more cycle of latency and a ripple line outside the harmonics
MACHINE = "latency=3 extra_lines=250 extra_amps=0.4"


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The model, the project (queue 4, 2 slots), one without slots or queue, and a machine's file."""
    d = tmp_path_factory.mktemp("reload")
    save_model(d / "o.pt", HarmonicObserver(CONFIG, PARAMS))
    convert(d / "o.pt", d / "p")
    convert(d / "o.pt", d / "bare", HLSConfig(max_latency=2, max_extra_lines=0))
    return d


@pytest.fixture(scope="module")
def machine_file(root: Path) -> Path:
    out = root / "machine.bin"
    code = _cli_main("constants", root / "o.pt", "--project", root / "p", "-o", out, "--plant", MACHINE)
    assert code == 0 and out.stat().st_size > 4 * HEADER_WORDS
    return out


def _cli_main(*argv: object) -> int:
    from spill_hls.cli import main

    return main([str(a) for a in argv])


def test_the_file_carries_the_machines_observer(root: Path, machine_file: Path) -> None:
    op = observer_op(read_constants(machine_file, load_ir(root / "p")))
    nominal = observer_op(load_ir(root / "p"))
    assert (op.latency, op.latency_max, op.lines) == (3, 4, 6) and nominal.latency == 2
    # the extra line takes the first free slot of every hypothesis; the last slot stays empty
    nu = np.asarray(op.nu).reshape(3, 6)
    assert (
        np.all(nu[:, 4] > 240)
        and np.all(nu[:, 5] == 0)
        and np.all(np.asarray(nominal.nu).reshape(3, 6)[:, 4:] == 0)
    )
    pv = np.asarray(op.prior_var)
    assert pv[4] > 0 and pv[5] == 0 and pv[6 + 5] == 0 and op.q[5] == 0 and op.q[6 + 5] == 0


@needs_csim
def test_a_reload_is_bit_exact_against_the_csim_on_that_machine(root: Path, machine_file: Path) -> None:
    r = verify_project(
        root / "p", spills=4, csim_spills=4, estimate=False, constants=machine_file, plant=MACHINE
    )
    assert r.bit is not None and r.bit.bit_exact and not r.failures, r.failures
    assert any("those of the observer rebuilt for latency=3" in n for n in r.notes), r.notes
    assert abs(float(r.sdf_loss.mean())) < 0.01
    # the reload acts: on the same samples, the nominal constants answer otherwise
    samples = r.intensity_fixed
    words = {}
    for name, design in (
        ("nominal", load_ir(root / "p")),
        ("reloaded", read_constants(machine_file, load_ir(root / "p"))),
    ):
        em = Emulator(design, samples.shape[0])
        em.reset()
        words[name] = np.stack([em.step(samples[:, k])[1] for k in range(samples.shape[1])], 1)
    assert np.count_nonzero(words["reloaded"] != words["nominal"]) > samples.size // 2


#: the true machine behind an identification that got its line right and its latency one short
TRUE_PLANT = "latency=4 extra_lines=250 extra_amps=0.4"


@needs_csim
def test_identified_constants_run_on_the_true_plant(root: Path, machine_file: Path) -> None:
    """--machine names the constants' machine (the float reference), --plant the loop's: the loss is
    the fixed point's on the true plant, not the two machines' difference."""
    r = verify_project(
        root / "p", spills=4, csim_spills=4, estimate=False, constants=machine_file,
        plant=TRUE_PLANT, machine=MACHINE,
    )  # fmt: skip
    assert r.bit is not None and r.bit.bit_exact and not r.failures, r.failures
    assert any("loop machine: latency=4" in n for n in r.notes), r.notes
    assert abs(float(r.sdf_loss.mean())) < 0.01


def test_constants_of_another_machine_than_the_reference_are_refused(
    root: Path, machine_file: Path, capsys: pytest.CaptureFixture
) -> None:
    """Without --machine the reference is the plant's observer: constants written for another
    machine would make the SDF loss the identification's error, so verify refuses them."""
    line = one_error_line(
        capsys, "verify", root / "p", "--constants", machine_file, "--plant", TRUE_PLANT,
        "--spills", "2", "--csim-spills", "0",
    )  # fmt: skip
    assert "give the machine they were written for with --machine" in line, line


def _tampered(src: Path, dst: Path, word: int, value: int) -> Path:
    data = bytearray(src.read_bytes())
    data[4 * word : 4 * word + 4] = int(value).to_bytes(4, "little")
    dst.write_bytes(bytes(data))
    return dst


@pytest.fixture(scope="module")
def bad_files(root: Path, machine_file: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bad")
    other = d / "other_shape.bin"  # the bare project's (queue 2, 4 line slots): another shape
    assert _cli_main("constants", root / "o.pt", "--project", root / "bare", "-o", other) == 0
    truncated = d / "truncated.bin"
    truncated.write_bytes(machine_file.read_bytes()[:-4])
    return {
        "format version 7": _tampered(machine_file, d / "version.bin", 2, 7),
        "another shape (max latency 2, this project's 4)": other,
        "another project": _tampered(machine_file, d / "project.bin", 3, 0x12345678),
        "a block of": truncated,
        "latency 9 outside [1, 4]": _tampered(machine_file, d / "latency.bin", HEADER_WORDS, 9),
    }


def test_a_wrong_file_is_refused_in_one_line_by_constants_and_verify(
    root: Path, bad_files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    for expect, path in bad_files.items():
        msg = one_error_line(capsys, "constants", "--project", root / "p", "--check", path)
        assert expect in msg, msg
        msg = one_error_line(capsys, "verify", root / "p", "--spills", 1, "--constants", path)
        assert expect in msg, msg
    assert "--plant needs --constants" in one_error_line(capsys, "verify", root / "p", "--plant", "latency=3")


@needs_csim
def test_a_wrong_file_is_refused_in_one_line_by_the_testbench(
    root: Path, bad_files: dict[str, Path], machine_file: Path
) -> None:
    exe = build_csim(root / "p", build_type="")
    inputs = root / "p" / "tb_data" / "inputs.txt"
    for expect, path in bad_files.items():
        r = subprocess.run(
            [str(exe), "--constants", str(path), str(inputs), str(root / "out.txt")],
            capture_output=True,
            text=True,
        )
        lines = r.stderr.strip().splitlines()
        assert (
            r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: ") and expect in lines[0]
        ), r.stderr
    r = subprocess.run(
        [str(exe), "--constants", str(machine_file), str(inputs), str(root / "out.txt")], capture_output=True
    )
    assert r.returncode == 0, r.stderr


def test_unused_slots_and_a_deeper_queue_change_no_action_word(root: Path) -> None:
    """Zero prior variance and zero random walk keep an unused slot's coefficients at exactly 0, and
    adding exact zeros to a float sum changes no bit: the design with 2 spare slots and a queue for
    latency 4 answers every tick as the design without (4 lines, queue 2)."""
    ir, bare = load_ir(root / "p"), load_ir(root / "bare")
    assert (observer_op(ir).lines, observer_op(bare).lines) == (6, 4)
    ctl = EmulatedController(ir)
    with torch.no_grad():
        run_loop(ctl, SpillBatch.draw(evaluation_seeds(6), CONFIG))
    assert len(np.unique(ctl.raw)) > 100, "the controller must act, or equality proves little"
    em = Emulator(bare, 6)
    em.reset()
    words = np.stack([em.step(ctl.inputs[:, k])[1] for k in range(ctl.inputs.shape[1])], 1)
    assert compare(ctl.raw, words).bit_exact


@needs_csim
def test_the_nominal_block_of_the_testbench_is_the_nominal_file(root: Path, tmp_path: Path) -> None:
    """Without --constants the csim runs the nominal machine: the same words as with its file."""
    nominal = tmp_path / "nominal.bin"
    assert _cli_main("constants", root / "o.pt", "--project", root / "p", "-o", nominal) == 0
    exe = build_csim(root / "p", build_type="")
    rng = np.random.default_rng(1)
    s = 1.0 + 0.3 * rng.standard_normal((2, 80))
    assert np.array_equal(run_csim(exe, s), run_csim(exe, s, nominal))


def test_convert_and_constants_refuse_what_does_not_fit(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p, model = str(root / "p"), str(root / "o.pt")
    for plant, expect in (
        ("latency=5", "latency 5 is above the design's --max-latency 4"),
        ("slow_fraction=0", "transit compartments"),
        ("extra_lines=250,320,400 extra_amps=0.1,0.1,0.1", "7 ripple lines, the design has 6 line slots"),
    ):
        msg = one_error_line(
            capsys, "constants", model, "--project", p, "-o", tmp_path / "m.bin", "--plant", plant
        )
        assert expect in msg, msg
    assert not (tmp_path / "m.bin").exists()
    msg = one_error_line(capsys, "constants", model, "--project", p, "-o", root / "machine.bin")
    assert "exists" in msg
    save_model(tmp_path / "l5.pt", HarmonicObserver(SpillConfig(cycles=80, latency=5), PARAMS))
    msg = one_error_line(capsys, "convert", tmp_path / "l5.pt", "-o", tmp_path / "q")
    assert "above --max-latency 4" in msg
    assert "--max-latency must be in [1, 64]" in one_error_line(
        capsys, "convert", model, "-o", tmp_path / "q", "--max-latency", "0"
    )
    code, out, _ = run_cli(capsys, "convert", tmp_path / "l5.pt", "-o", tmp_path / "q", "--max-latency", "5")
    assert code == 0 and load_ir(tmp_path / "q").layers[0].latency_max == 5
