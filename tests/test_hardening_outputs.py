"""Nothing a user made is lost; names and outputs (reliability review 2026-12-25, issue 31): M7-M11,
M16, L7, L9, L11-L15. Each test names its defect and failed before its fix."""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import platform
import re
import signal
import subprocess
import sys
import threading
import zipfile
from dataclasses import asdict
from pathlib import Path

import pytest
from _cli import one_error_line, run_cli
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spill_hls import outputs, vendor
from spill_hls.artifact import resolve_model_path, save_model
from spill_hls.controllers import PIDController
from spill_hls.errors import SpillHlsError
from spill_hls.ir import IR, load_ir
from spill_hls.training import experiments
from spill_hls.training.experiments import Budget, CellCache, CellLock, wait_for_locks

ESC = "\x1b"


def _pid(tmp_path: Path, name: str) -> Path:
    """builtin:pid's model file under another name."""
    dest = tmp_path / name
    dest.write_bytes(resolve_model_path("builtin:pid").read_bytes())
    return dest


def _files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}


@pytest.fixture
def proj(capsys, tmp_path) -> Path:
    p = tmp_path / "proj"
    assert run_cli(capsys, "convert", "builtin:pid", "-o", p)[0] == 0
    return p


# ----- M8: convert --force keeps (or refuses) what it did not write


def test_m8_force_keeps_user_files(capsys, proj, tmp_path):
    """M8: `convert --force` deleted Vitis results and notes the user kept in the project."""
    (proj / "csynth_report.txt").write_text("6 hours of csynth")
    (proj / "pid_prj" / "solution1").mkdir(parents=True)
    (proj / "pid_prj" / "solution1" / "x.v").write_text("rtl")
    (proj / "firmware" / "notes.txt").write_text("mine")
    (proj / "verify_report.md").write_text("the old design's report")  # verify's: replaced with the project
    code, _, err = run_cli(
        capsys, "convert", "builtin:pid", "-o", proj, "--force", "--precision", "ap_fixed<18,8,AP_RND,AP_SAT>"
    )
    assert code == 0, err
    assert "ap_fixed<18,8,AP_RND,AP_SAT>" in (proj / "ir.json").read_text()
    assert (proj / "csynth_report.txt").read_text() == "6 hours of csynth"
    assert (proj / "pid_prj" / "solution1" / "x.v").read_text() == "rtl"
    assert (proj / "firmware" / "notes.txt").read_text() == "mine"
    assert not (proj / "verify_report.md").exists()
    assert "kept 3 entries" in err and "csynth_report.txt" in err and "pid_prj" in err
    assert [p.name for p in tmp_path.iterdir()] == ["proj"]  # no stage or old project left


def test_m8_manifest_lists_exactly_the_files_convert_wrote(proj):
    """M8: the project's own files, with their sha256 (the format of `sha256sum -c`)."""
    listed = dict(
        reversed(line.split("  ", 1)) for line in (proj / "manifest.sha256").read_text().splitlines()
    )
    on_disk = {k: hashlib.sha256(v).hexdigest() for k, v in _files(proj).items() if k != "manifest.sha256"}
    assert listed == on_disk and "ir.json" in listed and "firmware/weights.h" in listed


def test_m8_force_refuses_an_edited_project_file(capsys, proj):
    """M8: a file convert wrote and the user edited is refused, not replaced."""
    weights = proj / "firmware" / "weights.h"
    weights.write_text(weights.read_text() + "// tuned by hand\n")
    before = _files(proj)
    line = one_error_line(capsys, "convert", "builtin:pid", "-o", proj, "--force")
    assert "weights.h was changed since convert wrote it" in line
    assert _files(proj) == before


def test_m8_force_refuses_a_folder_without_a_manifest(capsys, proj, tmp_path):
    """M8: any folder holding a spill-hls ir.json counted as a project: a notebook beside a copied
    ir.json was deleted."""
    analysis = tmp_path / "analysis"
    analysis.mkdir()
    (analysis / "notebook.ipynb").write_text('{"cells": "weeks of work"}')
    (analysis / "ir.json").write_bytes((proj / "ir.json").read_bytes())
    line = one_error_line(capsys, "convert", "builtin:pid", "-o", analysis, "--force")
    assert "manifest.sha256" in line
    assert (analysis / "notebook.ipynb").read_text() == '{"cells": "weeks of work"}'


def test_m8_force_refuses_a_user_file_where_the_new_project_writes(capsys, proj, monkeypatch):
    """M8: a user's file at a path the new project needs is refused (the old project untouched)."""
    from spill_hls.hls import destination

    (proj / "extra.txt").write_text("mine")
    real = destination.write_manifest

    def also_extra(root):  # a new project that writes extra.txt itself
        (root / "extra.txt").write_text("generated")
        real(root)

    monkeypatch.setattr(destination, "write_manifest", also_extra)
    before = _files(proj)
    line = one_error_line(capsys, "convert", "builtin:pid", "-o", proj, "--force")
    assert "extra.txt: not written by convert" in line
    assert _files(proj) == before


# ----- L17: a verify during convert --force


def _flock(folder: Path, how: int) -> int:
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    fcntl.flock(fd, how | fcntl.LOCK_NB)
    return fd


def test_l17_convert_force_refuses_while_a_verify_reads_the_project(capsys, proj):
    """L17: convert --force swapped the project under a running verify, which then wrote the old
    design's PASS into the new project."""
    before = _files(proj)
    fd = _flock(proj, fcntl.LOCK_SH)  # what verify holds from its first read to its report
    try:
        line = one_error_line(capsys, "convert", "builtin:gru16", "-o", proj, "--force")
    finally:
        os.close(fd)
    assert "a verify is running on it" in line
    assert _files(proj) == before


def test_l17_verify_refuses_while_convert_replaces_the_project(capsys, proj):
    """L17: the other order: convert holds the folder while it swaps."""
    fd = _flock(proj, fcntl.LOCK_EX)
    try:
        line = one_error_line(capsys, "verify", proj, "--spills", "2", "--csim-spills", "0")
    finally:
        os.close(fd)
    assert "convert --force is replacing it" in line
    assert not (proj / "verify_report.md").exists()


# ----- M7, L12: every output through the checked, atomic, link-refusing writer


def test_m7_simulate_plot_refuses_links(capsys, tmp_path):
    """M7: `simulate --plot` wrote through a dangling link without --force, and through a link to
    a user's file with it."""
    dangling = tmp_path / "dang.png"
    dangling.symlink_to(tmp_path / "created_through_link.txt")
    assert "symbolic link" in one_error_line(capsys, "simulate", "--spills", "1", "--plot", dangling)
    assert not (tmp_path / "created_through_link.txt").exists()
    victim = tmp_path / "victim"
    victim.write_text("USER DATA")
    link = tmp_path / "link.png"
    link.symlink_to(victim)
    line = one_error_line(capsys, "simulate", "--spills", "1", "--plot", link, "--force")
    assert "symbolic link" in line and victim.read_text() == "USER DATA"
    assert "cannot write" in one_error_line(capsys, "simulate", "--spills", "1", "--plot", "/proc/x.png")


def test_m7_simulate_record_link_refused_before_the_run(capsys, tmp_path, monkeypatch):
    """M7: a --record link was refused only after the whole simulation."""
    import spill_hls.loop

    def no_run(*args, **kwargs):
        raise AssertionError("the spills ran before the output was checked")

    monkeypatch.setattr(spill_hls.loop, "run_loop", no_run)
    link = tmp_path / "log.h5"
    link.symlink_to(tmp_path / "elsewhere.h5")
    line = one_error_line(capsys, "simulate", "--spills", "1", "--record", link, "--force")
    assert "symbolic link" in line and not (tmp_path / "elsewhere.h5").exists()


@pytest.mark.parametrize("command", ["simulate", "evaluate"])
def test_m7_l12_an_interrupted_plot_leaves_the_old_file(capsys, tmp_path, monkeypatch, command):
    """M7, L12: simulate's and evaluate's --plot were written in place: an interrupt or a full disk
    left a truncated PNG instead of the old one."""
    import matplotlib.figure

    png = tmp_path / "fig.png"
    png.write_bytes(b"the old figure")

    def fail(self, fname, **kwargs):
        Path(fname).write_bytes(b"half a PNG")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", fail)
    argv = ["simulate"] if command == "simulate" else ["evaluate", "builtin:pid"]
    argv += ["--spills", "1"]
    assert run_cli(capsys, *argv, "--plot", png, "--force")[0] == 2
    assert png.read_bytes() == b"the old figure"
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]


def test_l12_figure1_json_is_written_whole(capsys, tmp_path, monkeypatch):
    """L12: figure1.json and figure1.md were written in place; a truncated figure1.json then made
    every later run refuse without --force."""
    out = tmp_path / "e"
    assert run_cli(capsys, "experiment", "figure1", "--quick", "--quiet", "-o", out)[0] == 0
    old = json.loads((out / "figure1.json").read_text())
    old["raw_sdf"] = 0.5  # an older run's figure
    (out / "figure1.json").write_text(json.dumps(old))
    replace = os.replace

    def interrupted(src, dst):
        if Path(dst).name == "figure1.json":
            raise KeyboardInterrupt
        replace(src, dst)

    monkeypatch.setattr(outputs.os, "replace", interrupted)
    assert run_cli(capsys, "experiment", "figure1", "--quick", "--quiet", "-o", out, "--force")[0] == 130
    assert json.loads((out / "figure1.json").read_text()) == old
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]


# ----- M16, L7, M9: untrusted names escaped before the terminal, Markdown and plots


def _tampered(proj: Path, dest: Path, edit) -> Path:
    import shutil

    shutil.copytree(proj, dest)
    d = json.loads((dest / "ir.json").read_text())
    edit(d)
    (dest / "ir.json").write_text(json.dumps(d, indent=1))
    return dest


def test_m16_names_in_ir_json_are_refused(capsys, proj, tmp_path):
    """M16: ir.json's name reached verify's output raw: a forged PASS block, then a clear-screen."""
    forged = (
        "pid)\n  SDF loss   mean +0.00000\n  PASS\n```\n# injected\n[click](http://x.invalid)\n```\n\x1b[2J"
    )

    def rename(d):
        d["name"] = forged

    p = _tampered(proj, tmp_path / "pn", rename)
    code, out, err = run_cli(capsys, "verify", p, "--spills", "2", "--csim-spills", "0")
    assert code == 2 and out == "" and ESC not in err and len(err.strip().splitlines()) == 1
    assert "name must be" in err and not (p / "verify_report.md").exists()

    def tensor(d):
        d["tensors"][0]["name"] = "e\x1b[31m"

    p = _tampered(proj, tmp_path / "pt", tensor)
    line = one_error_line(capsys, "verify", p, "--spills", "2", "--csim-spills", "0")
    assert "C identifier" in line and ESC not in line
    with pytest.raises(SpillHlsError):
        load_ir(p)


def test_m16_error_lines_show_names_escaped(capsys, tmp_path):
    """M16, L7: a file name with ESC sequences and a newline reached the terminal as is: a line of
    its own (a forged verdict) and a clear-screen."""
    code, out, err = run_cli(capsys, "convert", tmp_path / "a\x1b[2Jb\nPASS.pt", "-o", tmp_path / "p")
    first, *rest = err.splitlines()
    assert code == 2 and first.startswith("error: ") and first.endswith("a?[2Jb") and ESC not in err
    assert rest == ["  PASS.pt"]  # below the error line, indented: never a line of its own


def test_l7_model_name_cannot_inject_markdown_into_the_readme(capsys, tmp_path, monkeypatch):
    """L7: a backtick in the model file name closed the README's code span; the <img> and the
    link after it were live Markdown/HTML."""
    monkeypatch.chdir(tmp_path)
    name = "x` <img src=x onerror=alert(1)> [click](javascript:alert(1)) `.pt"
    _pid(tmp_path, name)
    code, out, err = run_cli(capsys, "convert", name, "-o", "readme_inj")
    assert code == 0, err
    line = (tmp_path / "readme_inj" / "README.md").read_text().splitlines()[2]
    span = re.fullmatch(r"Generated by spill-hls \S+ from (`+)(.*?)\1 \(sha256 .*", line)
    assert span is not None and span.group(2) == name  # the whole name is inside one code span
    assert len(span.group(1)) == 2
    plain = _pid(tmp_path, "plain.pt")  # an ordinary name renders as before: `name`
    assert run_cli(capsys, "convert", plain.name, "-o", "plain")[0] == 0
    assert "from `plain.pt` (sha256" in (tmp_path / "plain" / "README.md").read_text()
    esc = _pid(tmp_path, "esc\x1b[31mRED\x1b[0m.pt")
    code, out, err = run_cli(capsys, "convert", esc.name, "-o", "escp")
    assert code == 0 and ESC not in out + err and "esc?[31mRED?[0m.pt" in out


def test_m9_m16_report_escapes_notes_and_mathtext_names(capsys, proj):
    """M9: a `$` in a name crashed the report's plots after the whole run (Matplotlib mathtext);
    M16: notes (ir.json's warnings, source.model) went into the Markdown raw."""
    from spill_hls.verify.check import verify_project
    from spill_hls.verify.report import write_report

    r = verify_project(proj, 2, 0.005, 0, 1)
    r.name = r"pid $\frac{$ x"
    r.notes.append("[click](http://x.invalid) <img src=x> `code` \x1b[2J")
    write_report(r)
    md = (proj / "verify_report.md").read_text()
    assert r"\[click\](http://x.invalid) \<img src=x\> \`code\` ?\[2J" in md
    assert not re.search(r"(?<!\\)<img", md) and ESC not in md
    assert (proj / "verify_sdf.png").stat().st_size > 1000


def test_m9_a_failed_report_leaves_the_old_one_whole(capsys, proj, monkeypatch):
    """M9: the report was written file by file: a failure in the plots left the new
    verify_report.md beside the previous run's PNGs."""
    from spill_hls.verify import report
    from spill_hls.verify.check import verify_project

    r = verify_project(proj, 2, 0.005, 0, 1)
    report.write_report(r)
    before = {f: (proj / f).read_bytes() for f in report.FILES}

    def broken(*args):
        raise ValueError("a plot failed")

    monkeypatch.setattr(report, "_plots", broken)
    r.spills = 1  # a different report
    with pytest.raises(ValueError):
        report.write_report(r)
    assert {f: (proj / f).read_bytes() for f in report.FILES} == before
    assert not [p.name for p in proj.iterdir() if p.name.startswith(".")]


def test_m9_mathtext_in_model_names_plots(capsys, tmp_path, monkeypatch):
    """M9: `evaluate 'pid_$$.pt' --plot` and `simulate --controller 'pid_$\\frac{$.pt' --plot`
    were tracebacks after the run (pyparsing ParseException), no PNG."""
    monkeypatch.chdir(tmp_path)
    _pid(tmp_path, "pid_$$.pt")
    code, _, err = run_cli(capsys, "evaluate", "pid_$$.pt", "--spills", "2", "--plot", "ev.png")
    assert code == 0 and (tmp_path / "ev.png").stat().st_size > 1000, err
    _pid(tmp_path, "pid_$\\frac{$.pt")
    code, _, err = run_cli(
        capsys, "simulate", "--spills", "2", "--controller", "pid_$\\frac{$.pt", "--plot", "s.png"
    )
    assert code == 0 and (tmp_path / "s.png").stat().st_size > 1000, err


# ----- M10, M11: experiment cells and their locks


def _table1_cells(root: Path) -> tuple[CellCache, list]:
    from spill_hls.training.ray_sweep import missing_cells

    budget = Budget.quick()
    return CellCache(root, budget, "cpu", False, 0), missing_cells("table1", root, budget, True)


@pytest.mark.parametrize("kind", ["truncated", "empty-cell", "list", "utf16", "string-sdf"])
def test_m10_corrupt_cell_is_set_aside_not_a_traceback(capsys, tmp_path, kind):
    """M10: a truncated or conflicted cell file made every later run a traceback (JSONDecodeError,
    KeyError, TypeError, UnicodeDecodeError)."""
    out = tmp_path / "e"
    cache, cells = _table1_cells(out)
    cell = cells[0]
    path = cache.path(cell)
    path.parent.mkdir(parents=True)
    good = {"cell": asdict(cell), "label": "PID+GS", "sdf_mean": 0.9, "sdf_std": 0.1}
    path.write_bytes(
        {
            "truncated": json.dumps(good).encode()[:30],
            "empty-cell": b'{"cell": {}}',
            "list": b"[1, 2, 3]",
            "utf16": b"\xff\xfe{\x00",
            "string-sdf": json.dumps(dict(good, sdf_mean="0.99")).encode(),
        }[kind]
    )
    argv = ["experiment", "table1", "--quick", "--quiet", "--max-cells", "0", "-o", out]
    code, _, err = run_cli(capsys, *argv)
    assert code == 0, err
    assert f"{path}: not a cell record" in err
    assert not path.exists() and path.with_name(path.name + ".bad").exists()  # kept, not lost
    assert json.loads((out / "table1.json").read_text())["cells"][0] is None  # not run


def test_m11_empty_and_reused_pid_locks_are_free(tmp_path):
    """M11: an empty lock (a kill between create and write) blocked its cell forever; a lock naming
    a PID the system had reused (here 1, which always runs) made the run wait forever."""
    path = tmp_path / "cell.lock"
    path.write_text("")
    lock = CellLock(path)
    assert lock.acquire()
    lock.release()
    path.write_text(f"{platform.node()} 1\n")
    waiter = threading.Thread(target=wait_for_locks, args=({path},), daemon=True)
    waiter.start()
    waiter.join(10)
    assert not waiter.is_alive()
    lock = CellLock(path)
    assert lock.acquire() and path.read_text().split() == [platform.node(), str(os.getpid())]
    lock.release()


def test_m11_a_live_holder_keeps_its_lock_until_it_dies(tmp_path):
    """M11: the lock is the kernel's, held by a live process however it is killed."""
    path = tmp_path / "cell.lock"
    code = (
        "import sys, time; from pathlib import Path; "
        "from spill_hls.training.experiments import CellLock; "
        f"assert CellLock(Path({str(path)!r})).acquire(); print('held', flush=True); time.sleep(60)"
    )
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        assert not CellLock(path).acquire()
        assert experiments._held(path)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert not experiments._held(path)
    lock = CellLock(path)
    assert lock.acquire()
    lock.release()


# ----- L13: two train runs to one -o


def test_l13_a_model_written_meanwhile_is_kept_and_this_one_saved_beside(capsys, tmp_path, monkeypatch):
    """L13: the slower of two `train` runs to one -o trained to the end, then refused to save."""
    from spill_hls.training import pid_gd

    out = tmp_path / "race.pt"
    real = pid_gd.train_pid_gd

    def and_another_run(*args, **kwargs):
        result = real(*args, **kwargs)
        save_model(out, PIDController(1.0, 0.0, 0.0), {"note": "the other run"})
        return result

    monkeypatch.setattr(pid_gd, "train_pid_gd", and_another_run)
    code, stdout, err = run_cli(capsys, "train", "pid-gd", "--train-spills", "2", "--steps", "1", "-o", out)
    assert code == 0, err
    assert "race.pt was written by another run meanwhile" in err
    assert f"wrote {tmp_path / 'race.1.pt'}" in stdout
    import torch

    assert torch.load(out, weights_only=True)["provenance"]["note"] == "the other run"
    assert "command" in torch.load(tmp_path / "race.1.pt", weights_only=True)["provenance"]


# ----- L9: FIFOs


def _returns(fn, *args) -> BaseException | None:
    """Run fn(*args) in a thread; the exception it raised (None: returned), failing if it blocks."""
    caught: list[BaseException | None] = [None]

    def target():
        try:
            fn(*args)
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            caught[0] = exc

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(10)
    assert not t.is_alive(), f"{fn.__name__} blocked on a FIFO"
    return caught[0]


def test_l9_fifo_as_config_or_ir_json_is_refused(capsys, tmp_path):
    """L9: a FIFO as --config or as a project's ir.json blocked open() forever."""
    from spill_hls.convert.yaml_input import read_yaml

    fifo = tmp_path / "c.yaml"
    os.mkfifo(fifo)
    exc = _returns(read_yaml, fifo)
    assert isinstance(exc, SpillHlsError) and "FIFO" in str(exc)
    (tmp_path / "p").mkdir()
    os.mkfifo(tmp_path / "p" / "ir.json")
    exc = _returns(load_ir, tmp_path / "p")
    assert isinstance(exc, SpillHlsError) and "FIFO" in str(exc)


# ----- L11: the csim testbench's input parser (and its fuzz, L15)


@pytest.fixture(scope="module")
def pid_csim(tmp_path_factory) -> Path:
    from spill_hls.convert.api import convert
    from spill_hls.verify.csim import build_csim

    root = tmp_path_factory.mktemp("csim")
    convert("builtin:pid", root / "p")
    return build_csim(root / "p", build_type="", build_dir=root / "build")


def _csim(exe: Path, folder: Path, text: str) -> tuple[int, str, int]:
    """(exit status, stderr, ticks written) of the csim on an INPUTS file holding `text`."""
    inp, out = folder / "in.txt", folder / "out.txt"
    inp.write_text(text)
    out.unlink(missing_ok=True)
    p = subprocess.run([str(exe), str(inp), str(out)], capture_output=True, text=True, timeout=60)
    ticks = len(out.read_text().splitlines()) if out.exists() and p.returncode == 0 else 0
    return p.returncode, p.stderr, ticks


def test_l11_testbench_refuses_a_line_with_a_bad_token(pid_csim, tmp_path):
    """L11: `1 2 3 abc 4` was read as three samples, the rest of the line silently dropped."""
    code, err, _ = _csim(pid_csim, tmp_path, "# a comment\n1 2 3 abc 4\n")
    assert code == 2 and "line 2: not a number at column 7" in err
    code, err, ticks = _csim(pid_csim, tmp_path, "1 2 3\t4 \r\n0.5 0.25\n")  # CRLF and tabs are whitespace
    assert code == 0 and ticks == 6, err


_NUMBER = st.floats(allow_nan=False, allow_infinity=False, width=64).map(repr)
_JUNK = st.text(alphabet="gjkmoqrtuvwz!@%^&*,;:", min_size=1, max_size=4)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    lines=st.lists(
        st.lists(st.tuples(st.booleans(), _NUMBER, _JUNK), min_size=1, max_size=6), min_size=1, max_size=4
    ),
    sep=st.sampled_from([" ", "  ", "\t", " \t "]),
)
def test_l11_l15_fuzz_testbench_input_parser(pid_csim, tmp_path, lines, sep):
    """L11, L15: any mix of numbers and junk tokens: the csim reads every sample of a clean file
    (one tick each), and refuses a file with junk naming the first bad line, never a short read."""
    text = "".join(sep.join(num if ok else junk for ok, num, junk in line) + "\n" for line in lines)
    bad = [i for i, line in enumerate(lines, 1) if not all(ok for ok, _, _ in line)]
    code, err, ticks = _csim(pid_csim, tmp_path, text)
    if bad:
        assert code == 2 and f"line {bad[0]}: not a number" in err, (text, err)
    else:
        assert code == 0 and ticks == sum(len(line) for line in lines), (text, err)


# ----- L14: the vendor-header fetch


def _wheel(path: Path, members: dict[str, bytes]) -> str:
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("SPILL_HLS_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("XILINX_HLS", raising=False)
    wheels = tmp_path / "cache" / f"hls4ml-{vendor.HLS4ML_VERSION}" / "wheel"
    wheels.mkdir(parents=True)
    return wheels / f"hls4ml-{vendor.HLS4ML_VERSION}-py3-none-any.whl"


_AP = "hls4ml/templates/vivado/ap_types/"


def test_l14_vendor_fetch_refuses_members_outside_the_cache(cache, tmp_path, monkeypatch):
    """L14: a `../` in a member name was written outside the cache."""
    escape = _AP + "../../../../../x.h"
    digest = _wheel(cache, {_AP + "ap_fixed.h": b"x", _AP + "ap_int.h": b"y", escape: b"z"})
    monkeypatch.setattr(vendor, "HLS4ML_WHEEL_SHA256", digest, raising=False)
    assert vendor.vendor_ap_types_dir(fetch=True) is None
    assert not [p for p in tmp_path.rglob("x.h")]


def test_l14_vendor_fetch_checks_the_wheel_and_replaces_a_stale_folder(cache, monkeypatch):
    """L14: the wheel was pinned by version, not by hash; a leftover folder without the headers
    made every later fetch fail silently (the vendor tests then skipped forever)."""
    digest = _wheel(cache, {_AP + "ap_fixed.h": b"x", _AP + "ap_int.h": b"y"})
    target = cache.parent.parent / "ap_types"
    target.mkdir()
    (target / "leftover.h").write_text("stale")
    assert vendor.vendor_ap_types_dir(fetch=True) is None  # not the pinned wheel's hash
    monkeypatch.setattr(vendor, "HLS4ML_WHEEL_SHA256", digest, raising=False)
    assert vendor.vendor_ap_types_dir(fetch=True) == target
    assert sorted(p.name for p in target.iterdir()) == ["ap_fixed.h", "ap_int.h"]


# ----- L15: the ir.json fuzz over every kind, names included, and the emulator on the survivors


@pytest.fixture(scope="module")
def ir_dicts() -> dict[str, dict]:
    from spill_hls.convert.api import model_hls_config
    from spill_hls.convert.frontend import build_ir, load_for_convert
    from spill_hls.convert.precision import HLSConfig, load_config

    out = {}
    for name in ("pid", "tcn16", "observer"):
        side = model_hls_config(f"builtin:{name}")
        controller, source, ir_name = load_for_convert(f"builtin:{name}")
        cfg = load_config(side) if side is not None else HLSConfig()
        out[name] = build_ir(controller, cfg, ir_name, source).to_dict()
    return out


def _string_paths(o, prefix=()):
    if isinstance(o, str):
        yield prefix
    elif isinstance(o, dict):
        for k, v in o.items():
            yield from _string_paths(v, (*prefix, k))
    elif isinstance(o, list):
        for i, v in enumerate(o):
            yield from _string_paths(v, (*prefix, i))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(data=st.data())
def test_l15_m16_fuzz_ir_strings(ir_dicts, data):
    """L15, M16: any string field of a pid, TCN or observer IR replaced by text with control
    characters, Markdown or mathtext: refused in one line, or loaded with every name a plain
    identifier, and the emulator runs it for 60 ticks."""
    import copy

    import numpy as np

    from spill_hls.verify.emulator import Emulator

    d = copy.deepcopy(ir_dicts[data.draw(st.sampled_from(sorted(ir_dicts)))])
    paths = list(_string_paths(d))
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = data.draw(
            st.sampled_from(["", "e", "h", "x\x1b[2J", "a\nPASS", "[l](u)", "$\\frac{$", "é", "a b"])
            | st.text(max_size=8)
        )
    try:
        ir = IR.from_dict(d)
    except SpillHlsError as exc:
        assert "\n" not in str(exc) and ESC not in str(exc)
        return
    names = [ir.name] + [x.name for x in (*ir.tensors, *ir.layers, *ir.tables)]
    assert all(re.fullmatch(r"[A-Za-z0-9_]{1,64}", n) for n in names), names
    em = Emulator(ir, 2)
    em.reset()
    for s in np.linspace(0.0, 2.0, 60):
        actions, _ = em.step(np.full(2, s))
        assert np.isfinite(actions).all()


def _paths(o, prefix=()):
    yield prefix
    if isinstance(o, dict):
        for k, v in o.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(o, list) and not (o and all(type(x) in (int, float) for x in o)):
        for i, v in enumerate(o):
            yield from _paths(v, (*prefix, i))


_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**40), 2**40)
    | st.floats(allow_nan=False, width=64)
    | st.text(max_size=8)
    | st.sampled_from(["ap_fixed<16,6>", "ap_fixed<18,8,AP_RND,AP_SAT>", "e", "x\x1b[2J"]),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=6,
)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(data=st.data())
def test_l15_fuzz_ir_mutations_of_every_kind_through_the_emulator(ir_dicts, data):
    """L15: the ir.json fuzz mutated only gru16 and pid IRs and stopped at the loader. Here pid,
    TCN and observer IRs (a field deleted or replaced by any JSON value): one SpillHlsError line,
    or an IR the emulator runs for 60 ticks with finite actions; derandomised, so that a failure
    found once is found on every run."""
    import copy

    import numpy as np

    from spill_hls.verify.emulator import Emulator

    d = copy.deepcopy(ir_dicts[data.draw(st.sampled_from(sorted(ir_dicts)))])
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from([p for p in _paths(d) if p]))
        node = d
        for k in path[:-1]:
            node = node[k]
        if data.draw(st.booleans()) and isinstance(node, dict):
            del node[path[-1]]
        else:
            node[path[-1]] = data.draw(_VALUES)
    try:
        ir = IR.from_dict(d)
    except SpillHlsError as exc:
        assert "\n" not in str(exc) and ESC not in str(exc)
        return
    em = Emulator(ir, 2)
    em.reset()
    for s in np.linspace(-0.5, 3.0, 60):
        actions, _ = em.step(np.full(2, s))
        assert np.isfinite(actions).all()


def test_l15_ci_fails_where_the_sanitizer_runtime_is_missing(monkeypatch):
    """L15: the sanitizer tests skipped (and CI stayed green) where libasan/libubsan is missing;
    .ci/run sets SPILL_HLS_REQUIRE_SANITIZERS, under which a missing runtime fails."""
    import test_sanitizers

    if test_sanitizers.CXX is None:
        pytest.skip("no g++ here")
    monkeypatch.setenv("SPILL_HLS_REQUIRE_SANITIZERS", "1")
    try:
        test_sanitizers._runtime("libspill-hls-no-such-runtime.so")
        outcome: BaseException | None = None
    except BaseException as exc:  # noqa: BLE001 - pytest's skip and fail are BaseExceptions
        outcome = exc
    assert isinstance(outcome, pytest.fail.Exception), outcome


@pytest.mark.parametrize("append", [True, False])
def test_l12_a_failed_spill_log_write_leaves_the_old_log(tmp_path, append):
    """L12: `simulate --record` wrote the HDF5 log in place: a spill refused half-way (or an
    interrupt) left a log with some of the new spills appended, or, with --force, a truncated one."""
    import numpy as np

    from spill_hls.sim import SpillConfig
    from spill_hls.spill_log import LoggedSpill, write_spills

    t = SpillConfig().cycles

    def spill(seed, bad=False):
        s = np.ones(t)
        if bad:
            s[5] = np.nan
        return LoggedSpill(s, np.zeros(t), np.full(t, 30.0), "builtin:pid", SpillConfig(), seed=seed)

    path = tmp_path / "log.h5"
    write_spills(path, [spill(1)], append=False)
    before = path.read_bytes()
    with pytest.raises(SpillHlsError, match="finite"):
        write_spills(path, [spill(2), spill(3, bad=True)], append=append, force=True)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["log.h5"]
