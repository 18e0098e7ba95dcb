"""Spill logs: HDF5 round trip, appending that never rewrites, refusals in one line, text import."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from spill_hls.errors import SpillHlsError
from spill_hls.sim import SpillConfig
from spill_hls.spill_log import LoggedSpill, read_log, spill_from_text, write_spills

T = SpillConfig().cycles


def _spill(seed: int, controller: str = "builtin:pid") -> LoggedSpill:
    rng = np.random.default_rng(seed)
    return LoggedSpill(
        1.0 + 0.1 * rng.standard_normal(T),
        rng.standard_normal(T),
        30 + rng.standard_normal(T),
        controller,
        SpillConfig(),
        seed=seed,
    )


def test_round_trip_and_append_keeps_what_is_there(tmp_path) -> None:
    path = tmp_path / "log.h5"
    assert write_spills(path, [_spill(1), _spill(2)], append=False) == [0, 1]
    with h5py.File(path) as f:
        before = f["spills/000000/intensity"][()].copy()
    assert write_spills(path, [_spill(3, "builtin:observer")], append=True) == [2]
    log = read_log(path)
    assert [s.spill_id for s in log.spills] == [0, 1, 2]
    assert [s.controller for s in log.spills] == ["builtin:pid", "builtin:pid", "builtin:observer"]
    assert np.array_equal(log.spills[0].intensity, before)
    assert np.array_equal(log.spills[2].action, _spill(3).action)
    assert log.sample_period == 1e-4 and log.cycles == T and log.traces("current").shape == (3, T)
    with pytest.raises(SpillHlsError, match="exists; pass --append"):
        write_spills(path, [_spill(4)], append=False)


@pytest.mark.parametrize(
    ("damage", "words"),
    [
        (lambda f: f.attrs.__setitem__("format", "other"), "not a spill log"),
        (lambda f: f.attrs.__setitem__("units_action", "mA"), "action in 'mA'"),
        (lambda f: f["spills/000000/current"].attrs.__setitem__("units", "kA"), "current in 'kA'"),
        (lambda f: f["spills/000000"].__delitem__("action"), "no action trace"),
        (lambda f: f.attrs.__setitem__("version", 9), "version 9"),
    ],
)
def test_mislabelled_or_mixed_unit_logs_are_refused(tmp_path, damage, words) -> None:
    path = tmp_path / "log.h5"
    write_spills(path, [_spill(1)], append=False)
    with h5py.File(path, "a") as f:
        damage(f)
    with pytest.raises(SpillHlsError, match=words) as err:
        read_log(path)
    assert "\n" not in str(err.value)
    # appending to a broken log is refused before anything is written
    with pytest.raises(SpillHlsError):
        write_spills(path, [_spill(2)], append=True)


def test_truncated_traces_and_files_are_refused(tmp_path) -> None:
    path = tmp_path / "log.h5"
    write_spills(path, [_spill(1)], append=False)
    with h5py.File(path, "a") as f:
        del f["spills/000000/intensity"]
        f["spills/000000"].create_dataset("intensity", data=np.ones(T - 5)).attrs["units"] = "R_nom"
    with pytest.raises(SpillHlsError, match="says 430 ticks"):
        read_log(path)
    cut = tmp_path / "cut.h5"
    write_spills(cut, [_spill(1)], append=False)
    cut.write_bytes(cut.read_bytes()[:1000])
    with pytest.raises(SpillHlsError, match="not an HDF5 spill log"):
        read_log(cut)


def test_two_column_text_spill_imports_as_open_loop(tmp_path) -> None:
    times = np.arange(0, 43.5, 0.01)  # ms
    text = tmp_path / "spill.txt"
    np.savetxt(text, np.stack([times, 100 + 10 * np.sin(times)], 1))
    spill = spill_from_text(text)
    assert spill.open_loop and spill.intensity.shape == (T,) and abs(spill.intensity.mean() - 1.0) < 1e-12
    short = tmp_path / "short.txt"
    np.savetxt(short, np.stack([times[:100], np.ones(100)], 1))
    with pytest.raises(SpillHlsError, match="a spill has 430"):
        spill_from_text(short)
