"""train and evaluate arguments (reliability review D13, D15, D22): output locations are refused
before the work, and seeds or learning rates outside what the trainer takes are one line."""

from __future__ import annotations

import time

import pytest
from _cli import one_error_line


@pytest.mark.parametrize("out", ["/proc/spill-hls-m.pt", "/proc/version.pt"])
def test_train_output_checked_before_training(capsys, out):
    """D13: a read-only -o was refused only after the whole training (13.6 s; hours for real)."""
    t0 = time.perf_counter()
    line = one_error_line(
        capsys, "train", "gru", "--train-spills", "4", "--steps", "40", "--quiet", "-o", out, "--force"
    )
    assert time.perf_counter() - t0 < 3 and "cannot write" in line


def test_evaluate_plot_checked_before_evaluating(capsys, tmp_path):
    """D13: `--plot nodir/x.png` failed after the evaluation."""
    t0 = time.perf_counter()
    line = one_error_line(capsys, "evaluate", "builtin:gru16", "--plot", tmp_path / "nodir" / "x.png")
    assert time.perf_counter() - t0 < 3 and "does not exist" in line
    assert "cannot write" in one_error_line(capsys, "evaluate", "builtin:gru16", "--plot", "/proc/x.png")


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--seed", "99999999999999999999999"], "--seed"),  # D15: ValueError from torch.manual_seed
        (["--seed", "-1"], "--seed"),
        (["--lr", "inf"], "--lr"),  # D22: saved the initial gains, SDF -inf
        (["--lr", "nan"], "--lr"),
    ],
)
def test_train_numbers_refused(capsys, tmp_path, argv, needle):
    line = one_error_line(capsys, "train", "pid-gd", "--train-spills", "2", *argv, "-o", tmp_path / "s.pt")
    assert needle in line and not (tmp_path / "s.pt").exists()
