"""verify against hostile or unlucky project folders (reliability review D10, D11, D13, D15, D24,
D25, and `--csim-spills 0`): the csim is built afresh from the project's sources, in a folder of
verify's own, reports never follow a symbolic link, bad arguments are one line, and a skipped csim
is never a bit-accuracy PASS."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from _cli import one_error_line, run_cli, without_progress

from spill_hls.convert.api import convert

pytestmark = pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("g++") is None,
    reason="cmake and g++ are needed for the csim",
)


@pytest.fixture(scope="module")
def pid_project(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("vsafe")
    convert("builtin:pid", root / "pid")
    return root / "pid"


def _copy(project: Path, dest: Path) -> Path:
    shutil.copytree(project, dest, symlinks=True)
    return dest


def test_edited_header_is_rebuilt(capsys, pid_project, tmp_path):
    """D10: after an edit of include/fixed/quantise.hpp, verify reused the stale csim (bit-exact)."""
    p = _copy(pid_project, tmp_path / "stale")
    code, out, err = run_cli(capsys, "verify", p, "--spills", "4", "--csim-spills", "4")
    assert code == 0 and "bit-exact" in out, err
    q = p / "include" / "fixed" / "quantise.hpp"
    text = q.read_text()
    assert "case RND: return neg ? above : qb;" in text
    q.write_text(text.replace("case RND: return neg ? above : qb;", "case RND: return false;"))
    code, out, _ = run_cli(capsys, "verify", p, "--spills", "4", "--csim-spills", "4")
    assert code == 1 and "NOT bit-exact" in out


def test_reports_replace_symlinks_instead_of_following_them(capsys, pid_project, tmp_path):
    """D11: a verify_report.md symlink made verify overwrite the file it pointed to."""
    p = _copy(pid_project, tmp_path / "sym")
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    for name in ("verify_report.md", "verify_report.json", "verify_sdf.png"):
        (p / name).symlink_to(victim)
    code, _, err = run_cli(capsys, "verify", p, "--spills", "2", "--csim-spills", "0")
    assert code == 0, err
    assert victim.read_text() == "precious"
    report = p / "verify_report.md"
    assert not report.is_symlink() and "spill-hls verify" in report.read_text()
    assert [f.name for f in p.iterdir() if f.name.startswith(".")] == []


def test_csim_skipped_is_not_a_bit_accuracy_pass(capsys, pid_project, tmp_path):
    p = _copy(pid_project, tmp_path / "skip")
    code, out, _ = run_cli(capsys, "verify", p, "--spills", "2", "--csim-spills", "0")
    assert code == 0
    assert "not checked against the csim" in out.splitlines()[-2]  # the verdict line itself
    code, out, _ = run_cli(capsys, "verify", p, "--spills", "2", "--csim-spills", "0", "--json")
    d = json.loads(out)
    assert d["csim_checked"] is False and d["bit_exact"] is None


def test_bad_arguments_are_one_line(capsys, pid_project, tmp_path):
    """D15: a model file as PROJECT gave UnicodeDecodeError; D13: a read-only project failed late."""
    model = pid_project / "model.pt"
    assert "not a folder" in one_error_line(capsys, "verify", model)
    for tol in ("nan", "inf", "-1"):
        assert "--tolerance" in one_error_line(capsys, "verify", pid_project, "--tolerance", tol)
    code, _, _ = run_cli(
        capsys,
        "verify",
        _copy(pid_project, tmp_path / "t"),
        "--spills",
        "2",
        "--csim-spills",
        "0",
        "--threads",
        "10000000000",
    )
    assert code == 0  # D15: pybind's "incompatible constructor arguments"; now capped


@pytest.fixture
def read_only_project(pid_project, tmp_path):
    """A copy of the project that cannot be written: a read-only tmpfs for root (permission bits
    do not stop root), the permission bits otherwise."""
    mnt = tmp_path / "ro"
    mnt.mkdir()
    if os.geteuid() != 0:
        p = _copy(pid_project, mnt / "p")
        mnt.chmod(0o555)
        p.chmod(0o555)
        yield p
        p.chmod(0o755)
        mnt.chmod(0o755)
        return
    if subprocess.run(["mount", "-t", "tmpfs", "tmpfs", str(mnt)], capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here to make a read-only folder")
    try:
        p = _copy(pid_project, mnt / "p")
        subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True, capture_output=True)
        yield p
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def test_read_only_project_refused_before_the_run(capsys, read_only_project):
    """D13: verify of a read-only project failed at verify_report.json, after the whole run."""
    line = one_error_line(capsys, "verify", read_only_project, "--csim-spills", "0")
    assert "cannot write" in line


def test_concurrent_verify_runs_of_one_project(pid_project, tmp_path):
    """D25: two verify runs of a project without build/ raced in CMake's try_compile (each now
    builds in a private folder)."""
    p = _copy(pid_project, tmp_path / "c")
    shutil.rmtree(p / "build", ignore_errors=True)
    cmd = [
        sys.executable,
        "-c",
        "import sys; from spill_hls.cli import main; sys.exit(main(sys.argv[1:]))",
        "verify",
        str(p),
        "--spills",
        "2",
        "--csim-spills",
        "2",
    ]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(3)]
    results = [(pr.wait(), pr.stdout.read().decode(), pr.stderr.read().decode()) for pr in procs]
    for pr in procs:
        pr.stdout.close()
        pr.stderr.close()
    assert all(rc == 0 and "bit-exact" in out for rc, out, _ in results), results


def test_project_folder_with_a_non_utf8_name(capsys, pid_project, tmp_path):
    """D24: the csim's output (which echoes the folder's name) was decoded strictly as UTF-8."""
    p = _copy(pid_project, tmp_path / os.fsdecode(b"bad\xffproj"))
    shutil.rmtree(p / "build", ignore_errors=True)
    (p / "firmware" / "controller.cpp").write_text("#error broken on purpose\n")  # echo the path
    code, _, err = run_cli(capsys, "verify", p, "--spills", "2", "--csim-spills", "2")
    assert code == 2 and without_progress(err).startswith("error: csim build failed")


def test_report_of_a_project_folder_with_a_non_utf8_name(capsys, pid_project, tmp_path):
    """D24: the report's markdown names the folder; a \xff byte in it raised UnicodeEncodeError
    (exit 1, traceback) after the whole verification had run."""
    p = _copy(pid_project, tmp_path / os.fsdecode(b"bad\xffproj"))
    code, out, err = run_cli(capsys, "verify", p, "--spills", "2", "--csim-spills", "0")
    assert code == 0 and without_progress(err) == "", err
    assert "PASS" in out and "bad?proj" in (p / "verify_report.md").read_text(encoding="utf-8")


@pytest.mark.parametrize(
    "expected, rc",
    [
        ("# kind float\n# tolerance nan\n12345.0\n12345.0\n12345.0\n", 2),  # D21: PASS, rc 0
        ("# kind float\n# tolerance inf\n0.0\n0.0\n0.0\n", 2),
        ("# kind float\n# tolerance 1e9\nnan\nnan\nnan\n", 1),  # NaN expected values fail
    ],
)
def test_testbench_refuses_nan_tolerance_and_values(pid_project, tmp_path, expected, rc):
    from spill_hls.verify.csim import build_csim

    exe = build_csim(_copy(pid_project, tmp_path / "tb"), build_type="")
    (tmp_path / "in.txt").write_text("1.0 1.1 0.9\n")
    (tmp_path / "e.txt").write_text(expected)
    files = [str(tmp_path / f) for f in ("in.txt", "out.txt", "e.txt")]
    r = subprocess.run([str(exe), *files], capture_output=True, text=True)
    assert r.returncode == rc and "PASS" not in r.stdout, (r.stdout, r.stderr)
