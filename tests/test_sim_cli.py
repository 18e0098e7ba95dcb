"""`spill-hls simulate` and `spill-hls compare-reference`: output, JSON, plot, and user errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _reference import reference_dir_or_skip

from spill_hls.cli import main


def run(capsys, *argv):
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_simulate_prints_mean_and_std(capsys):
    code, out, _ = run(capsys, "simulate", "--spills", "3", "--seed", "5")
    assert code == 0 and "SDF" in out and "+-" in out


def test_simulate_json_oracle_float64(capsys):
    code, out, _ = run(
        capsys,
        "simulate",
        "--spills",
        "4",
        "--seed",
        "0",
        "--controller",
        "oracle",
        "--dtype",
        "float64",
        "--json",
    )
    data = json.loads(out)
    assert code == 0 and data["spills"] == 4 and data["sdf_mean"] > 0.9 and data["sdf_std"] >= 0


def test_simulate_plot_and_no_overwrite(capsys, tmp_path):
    png = tmp_path / "fig1.png"
    code, _, _ = run(capsys, "simulate", "--spills", "1", "--controller", "oracle", "--plot", str(png))
    assert code == 0 and png.read_bytes()[:4] == b"\x89PNG"
    code, _, err = run(capsys, "simulate", "--spills", "1", "--plot", str(png))
    assert code == 2 and "--force" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--spills", "0"],
        ["simulate", "--spills", "x"],
        ["simulate", "--controller", "gru"],
        ["simulate", "--dtype", "float16"],
        ["simulate", "--device", "tpu"],
        ["simulate", "--seed", "-1"],
        ["simulate", "--plot", "fig.jpg"],
        ["compare-reference", "--spills", "5000"],
        ["compare-reference", "--reference-dir", "/no/such/dir"],
    ],
)
def test_bad_arguments_exit_2_with_one_line(capsys, argv):
    code, out, err = run(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: ")


def test_compare_reference_table_and_json(capsys):
    reference_dir_or_skip()
    code, out, _ = run(capsys, "compare-reference", "--spills", "5")
    assert code == 0 and "Normal.txt" in out and "bins < 0.1 x mean" in out
    code, out, _ = run(capsys, "compare-reference", "--spills", "5", "--json")
    data = json.loads(out)
    assert data["spills"] == 5 and "Pathological.txt" in data["reference"]
    assert 0 < data["model"]["mean"]["sdf"] < 1


def test_compare_reference_without_the_files_says_where_to_put_them(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("SPILL_HLS_REFERENCE_DIR", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, "compare-reference", "--spills", "5")
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1
    assert lines[0].startswith("error: reference spills") and "$SPILL_HLS_REFERENCE_DIR" in lines[0]


@pytest.mark.parametrize(
    "content", [b"", b"\xff\xfe\x00garbage\n", b"0 0\n1 nan\n2 3\n", b"0 0\n0.01 0\n", b"1 2 3\n4 5 6\n"]
)
def test_compare_reference_bad_file_is_one_line(capsys, tmp_path, content):
    (tmp_path / "Normal.txt").write_bytes(content)
    (tmp_path / "Pathological.txt").write_bytes(content)
    code, out, err = run(capsys, "compare-reference", "--spills", "2", "--reference-dir", str(tmp_path))
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1 and lines[0].startswith("error: "), err


def _synthetic_reference(folder: Path) -> Path:
    """Two made-up text spills (time in ms, protons per pulse) in the reference spills' format."""
    t = np.arange(0.0, 43.2, 0.01)
    for name, f in (("Normal.txt", 180.0), ("Pathological.txt", 300.0)):
        n = 1e8 * (1.0 + 0.5 * np.sin(2 * np.pi * f * t * 1e-3))
        (folder / name).write_text("".join(f"{a:.5f} {b:.1f}\n" for a, b in zip(t, n, strict=True)))
    return folder


def test_compare_reference_on_another_plant(capsys, tmp_path):
    """--plant takes the model to another machine (as identify writes it): a larger ripple lowers
    the model's SDF; a bad plant is one line."""
    ref = str(_synthetic_reference(tmp_path))
    base = ["compare-reference", "--spills", "8", "--reference-dir", ref, "--json"]
    code, out, _ = run(capsys, *base)
    nominal = json.loads(out)["model"]["mean"]["sdf"]
    code2, out2, _ = run(capsys, *base, "--plant", "ripple_amp=2.5")
    assert code == code2 == 0 and json.loads(out2)["model"]["mean"]["sdf"] < nominal - 0.05
    code, _, err = run(capsys, *base, "--plant", "no_such_field=1")
    assert code == 2 and len(err.strip().splitlines()) == 1
