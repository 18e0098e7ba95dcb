"""Where convert writes (reliability review D3, D4, D13, D14, D24): --force replaces only a
spill-hls project, whole and atomically, after reading the source model; protected folders and
non-project folders are refused up front; file names with odd bytes do not break the project."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from _cli import one_error_line, run_cli

from spill_hls.artifact import save_model
from spill_hls.controllers import PIDController
from spill_hls.hls import destination, project
from spill_hls.hls.destination import is_project


def _pid_model(path: Path) -> Path:
    return save_model(path, PIDController(1.0, 0.3, 0.1), {"note": "test"})


def test_reconvert_a_project_from_its_own_model(capsys, tmp_path, monkeypatch):
    """D3: `convert proj/model.pt -o proj --force` deleted proj/model.pt, the user's only copy."""
    monkeypatch.chdir(tmp_path)
    _pid_model(tmp_path / "mine.pt")
    assert run_cli(capsys, "convert", "mine.pt", "-o", "proj")[0] == 0
    (tmp_path / "mine.pt").unlink()
    before = (tmp_path / "proj" / "model.pt").read_bytes()
    code, _, err = run_cli(
        capsys,
        "convert",
        "proj/model.pt",
        "-o",
        "proj",
        "--force",
        "--precision",
        "ap_fixed<18,8,AP_RND,AP_SAT>",
    )
    assert code == 0, err
    assert (tmp_path / "proj" / "model.pt").read_bytes() == before
    assert "ap_fixed<18,8,AP_RND,AP_SAT>" in (tmp_path / "proj" / "ir.json").read_text()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no stage left behind


def test_force_refuses_a_folder_that_is_not_a_project(capsys, tmp_path):
    """D4: --force deleted every entry of any folder (.git, the user's thesis)."""
    scratch = tmp_path / "scratch"
    (scratch / "mycode").mkdir(parents=True)
    (scratch / "mycode" / "thesis.tex").write_text("precious")
    line = one_error_line(capsys, "convert", "builtin:pid", "-o", scratch, "--force")
    assert "not a spill-hls project" in line and "--force" not in line
    assert (scratch / "mycode" / "thesis.tex").read_text() == "precious"
    (scratch / ".git").mkdir()
    assert "repository" in one_error_line(capsys, "convert", "builtin:pid", "-o", scratch, "--force")
    assert (scratch / "mycode" / "thesis.tex").read_text() == "precious"


@pytest.mark.parametrize("where", ["/", "home", "cwd", "cwd_parent"])
def test_protected_folders_refused_without_suggesting_force(capsys, tmp_path, monkeypatch, where):
    """D4: `-o /` recommended --force."""
    home = tmp_path / "home"
    (home / "work").mkdir(parents=True)
    (home / "notes.txt").write_text("x")
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(home / "work")
    (home / "work" / "ir.json").write_text('{"format": "spill-hls-ir"}')  # even a project-looking cwd
    target = {"/": "/", "home": str(home), "cwd": ".", "cwd_parent": ".."}[where]
    for force in ([], ["--force"]):
        line = one_error_line(capsys, "convert", "builtin:pid", "-o", target, *force)
        assert "--force" not in line, line
    assert (home / "notes.txt").exists() and (home / "work" / "ir.json").exists()


def test_existing_project_needs_force_and_symlink_refused(capsys, tmp_path):
    proj = tmp_path / "p"
    assert run_cli(capsys, "convert", "builtin:pid", "-o", proj)[0] == 0
    assert is_project(proj)
    assert "--force" in one_error_line(capsys, "convert", "builtin:pid", "-o", proj)
    link = tmp_path / "link"
    link.symlink_to(proj)
    assert "symbolic link" in one_error_line(capsys, "convert", "builtin:pid", "-o", link, "--force")
    (tmp_path / "empty").mkdir()
    assert run_cli(capsys, "convert", "builtin:pid", "-o", tmp_path / "empty")[0] == 0


def test_unwritable_destination_refused_before_loading_the_model(capsys, tmp_path):
    """D13: `/proc/p` and read-only folders; the check comes before the (slow) model load."""
    line = one_error_line(capsys, "convert", "no-such-model.pt", "-o", "/proc/spill-hls-p")
    assert "cannot write" in line


@pytest.mark.parametrize("failure", [KeyboardInterrupt, OSError(28, "No space left on device")])
def test_interrupted_force_keeps_the_old_project(capsys, tmp_path, monkeypatch, failure):
    """D14: SIGINT during `convert --force` deleted the old project and left a half-written one.
    The interrupt (or a full disk) is injected while the new project's files are being written."""
    proj = tmp_path / "sigproj"
    assert run_cli(capsys, "convert", "builtin:pid", "-o", proj)[0] == 0
    before = {p.relative_to(proj): p.read_bytes() for p in proj.rglob("*") if p.is_file()}

    def fail(*args, **kwargs):
        raise failure

    monkeypatch.setattr(project, "_write_vectors", fail)
    code, _, err = run_cli(capsys, "convert", "builtin:gru16", "-o", proj, "--force")
    assert code == (130 if failure is KeyboardInterrupt else 2) and err.startswith("error: ")
    after = {p.relative_to(proj): p.read_bytes() for p in proj.rglob("*") if p.is_file()}
    assert after == before
    assert [p.name for p in tmp_path.iterdir()] == ["sigproj"]  # the stage is removed


def test_swap_without_renameat2_is_complete(capsys, tmp_path, monkeypatch):
    """Where the atomic exchange is unavailable, the two-rename fallback still swaps whole."""
    proj = tmp_path / "p"
    assert run_cli(capsys, "convert", "builtin:pid", "-o", proj)[0] == 0
    monkeypatch.setattr(destination, "_exchange", lambda a, b: False)
    assert run_cli(capsys, "convert", "builtin:pid", "-o", proj, "--force", "--table-size", "512")[0] == 0
    assert is_project(proj) and [p.name for p in tmp_path.iterdir()] == ["p"]


def test_non_utf8_model_file_name(capsys, tmp_path, monkeypatch):
    """D24: a model named bad\\xffname.pt gave UnicodeEncodeError and a half-written project."""
    monkeypatch.chdir(tmp_path)
    name = os.fsdecode(b"bad\xffname.pt")
    _pid_model(tmp_path / name)
    code, out, err = run_cli(capsys, "convert", name, "-o", "bb")
    assert code == 0, err
    readme = (tmp_path / "bb" / "README.md").read_text(encoding="utf-8")
    assert "bad\ufffdname.pt" in readme
    assert "project(bad_name_csim" in (tmp_path / "bb" / "CMakeLists.txt").read_text()
