"""Output files (reliability review D13, D17, D26): checked before the long work, written whole
through a rename, never through a link; an allocation failure is one line."""

from __future__ import annotations

import time

import pytest
import torch
from _cli import one_error_line

from spill_hls.errors import SpillHlsError
from spill_hls.outputs import atomic_path, check_output_file, write_text_atomic


def test_autotune_config_and_table_are_never_the_same_file(capsys, tmp_path):
    """D17: `-o auto.md` wrote the trials table over the YAML config, rc 0."""
    line = one_error_line(capsys, "autotune", "builtin:pid", "--spills", "4", "-o", tmp_path / "auto.md")
    assert ".yaml" in line and not (tmp_path / "auto.md").exists()


def test_autotune_output_checked_before_the_search(capsys, tmp_path):
    """D13: a read-only destination was refused only after the whole search."""
    t0 = time.perf_counter()
    line = one_error_line(capsys, "autotune", "builtin:gru16", "-o", "/proc/spill-hls/hls.yaml")
    assert time.perf_counter() - t0 < 3 and "cannot write" in line
    (tmp_path / "hls.md").write_text("my notes")
    line = one_error_line(capsys, "autotune", "builtin:gru16", "-o", tmp_path / "hls.yaml")
    assert "hls.md exists" in line and (tmp_path / "hls.md").read_text() == "my notes"


def test_check_output_file(tmp_path):
    (tmp_path / "d.png").mkdir()
    (tmp_path / "x.png").write_text("")
    (tmp_path / "link.png").symlink_to(tmp_path / "x.png")
    cases = [
        (tmp_path / "d.png", True, "not a file"),
        (tmp_path / "x.png", False, "--force"),
        (tmp_path / "link.png", True, "symbolic link"),
        ("/proc/x.png", True, "cannot write"),
        (tmp_path / "x.txt", True, ".png"),
    ]
    for path, force, needle in cases:
        with pytest.raises(SpillHlsError, match=needle):
            check_output_file(path, force, (".png",))
    new = tmp_path / "new" / "y.png"
    with pytest.raises(SpillHlsError, match="does not exist"):
        check_output_file(new, False, (".png",))
    assert check_output_file(new, False, (".png",), parents=True) == new


def test_atomic_write_replaces_a_link_and_cleans_up_on_failure(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("precious")
    (tmp_path / "report.md").symlink_to(victim)
    write_text_atomic(tmp_path / "report.md", "report")
    assert victim.read_text() == "precious" and (tmp_path / "report.md").read_text() == "report"
    with pytest.raises(RuntimeError), atomic_path(tmp_path / "report.md") as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert (tmp_path / "report.md").read_text() == "report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md", "victim"]


def test_allocation_failure_is_one_line(capsys, monkeypatch):
    """D26: `train pid-gd --train-spills 500000` ended in a DefaultCPUAllocator traceback. Here the
    same torch error comes from a real allocation the machine cannot satisfy."""
    import spill_hls.cli.evaluate as evaluate_cli

    def huge(args):
        torch.empty(1 << 60, dtype=torch.uint8)

    monkeypatch.setattr(evaluate_cli, "run", huge)
    line = one_error_line(capsys, "evaluate", "builtin:pid")
    assert "out of memory" in line
