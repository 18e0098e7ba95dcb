"""--plant: FIELD=VALUE pairs and machine.json, one parser; the extra ripple lines of a machine."""

from __future__ import annotations

import json

import numpy as np
import pytest

from spill_hls.errors import SpillHlsError
from spill_hls.sim import SpillBatch, SpillConfig
from spill_hls.sim.plant import machine_document, parse_plant, plant_label, read_machine


def test_pairs_set_absolute_values_of_every_kind() -> None:
    cfg = parse_plant("latency=3 ripple_amp=1.5 harmonics=60,90,120 clip=none extra_lines=90 extra_amps=0.5")
    assert (cfg.latency, cfg.ripple_amp, cfg.harmonics, cfg.clip) == (3, 1.5, (60.0, 90.0, 120.0), None)
    assert cfg.lines == (60.0, 90.0, 120.0, 90.0)
    assert plant_label(cfg).startswith("latency=3 harmonics=60,90,120")
    assert parse_plant(None) == SpillConfig()


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("latency=x", "not an integer"),
        ("latnecy=3", "unknown field 'latnecy'"),
        ("latency=0", "latency must be an integer"),
        ("latency=3 latency=4", "set twice"),
        ("extra_lines=90", "same length"),
        ("ripple_amp=nan", "not finite"),
        ("latency", "not FIELD=VALUE"),
    ],
)
def test_bad_pairs_are_one_line(spec: str, words: str) -> None:
    with pytest.raises(SpillHlsError, match=words) as err:
        parse_plant(spec)
    assert "\n" not in str(err.value)


def test_machine_json_round_trip_and_refusals(tmp_path) -> None:
    cfg = parse_plant("latency=4 f_screen=1500 extra_lines=95,210 extra_amps=0.3,0.2")
    path = tmp_path / "machine.json"
    path.write_text(json.dumps(machine_document(cfg, {"spills": 3})))
    assert parse_plant(str(path)) == cfg
    assert read_machine(path)[1]["identification"] == {"spills": 3}
    doc = machine_document(cfg)
    for change, words in (
        (lambda d: d.update(format="x"), "not a machine.json"),
        (lambda d: d.update(version=2), "version 2"),
        (lambda d: d["config"].update(latncy=3), "unknown SpillConfig field"),
        (lambda d: d["config"].update(latency=-1), "latency must be"),
    ):
        bad = json.loads(json.dumps(doc))
        change(bad)
        path.write_text(json.dumps(bad))
        with pytest.raises(SpillHlsError, match=words):
            parse_plant(str(path))
    path.write_text("{")
    with pytest.raises(SpillHlsError, match="not a machine.json"):
        parse_plant(str(path))


def test_extra_lines_leave_the_rest_of_a_spill_unchanged() -> None:
    seeds = range(5)
    plain = SpillBatch.draw(seeds, SpillConfig(), dtype=__import__("torch").float64)
    cfg = SpillConfig(extra_lines=(95.0,), extra_amps=(0.4,))
    extra = SpillBatch.draw(seeds, cfg, dtype=plain.dtype)
    diff = (extra.current - plain.current).numpy().reshape(5, -1)
    assert np.array_equal(extra.meas.numpy(), plain.meas.numpy())
    # what was added is one line at 95 Hz (mains-locked): its spectrum peaks there
    spec = np.abs(np.fft.rfft(diff, axis=1))
    freq = np.fft.rfftfreq(diff.shape[1], cfg.dt_sub)
    assert np.all(np.abs(freq[spec.argmax(1)] - 95.0) < 30.0)
    assert 0.05 < diff.std() < 0.5
    assert "extra_lines" not in SpillConfig().to_dict()  # keys of line-free machines unchanged
