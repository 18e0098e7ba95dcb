"""The package imports, the C++ core loads, and the CLI follows the error convention."""

import subprocess
import sys
from pathlib import Path

import spill_hls
from spill_hls import _core
from spill_hls.cli import main


def test_core_extension_loads():
    assert _core.__version__ == spill_hls.__version__


def test_version_is_written_once():
    """__init__.py holds it; the installed metadata and the C++ module read it from there."""
    from importlib.metadata import version

    assert version("spill-hls") == spill_hls.__version__ == _core.__version__
    root = Path(__file__).resolve().parents[1]  # the checkout the tests run from
    assert 'dynamic = ["version"]' in (root / "pyproject.toml").read_text()
    assert '\nversion = "' not in (root / "pyproject.toml").read_text()
    module = (root / "cpp" / "bindings" / "module.cpp").read_text()
    assert "SPILL_HLS_VERSION" in module and spill_hls.__version__ not in module


def test_unknown_command_exits_2_with_one_line(capsys):
    try:
        main(["no-such-command"])
    except SystemExit as exc:
        assert exc.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "spill_hls", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and spill_hls.__version__ in out.stdout


def test_unwritable_path_is_one_error_line(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["experiment", "table1", "--quick", "-o", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "Traceback" not in err[0]


def test_convert_refuses_a_part_it_cannot_estimate(capsys, tmp_path):
    assert main(["convert", "builtin:pid", "-o", str(tmp_path / "p"), "--part", "xc_nonesuch"]) == 2
    assert "unknown part 'xc_nonesuch'" in capsys.readouterr().err
    assert not (tmp_path / "p").exists()
