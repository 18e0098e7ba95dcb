"""identify: the machine's latency and ripple scale from a few short logged spills under the PID."""

from __future__ import annotations

import json

import torch
from _cli import run_cli

from spill_hls.artifact import load_model_with_payload
from spill_hls.identify.machine import identify_machine
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig
from spill_hls.sim.plant import parse_plant


def _logged(plant: SpillConfig, n: int = 2):
    spills = SpillBatch.draw(range(70, 70 + n), plant)
    with torch.no_grad():
        res = run_loop(load_model_with_payload("builtin:pid")[0], spills)
    return res.intensity.double().numpy(), res.action.double().numpy()


def test_identify_recovers_latency_and_ripple_scale() -> None:
    params = load_model_with_payload("builtin:observer")[0].params
    found = []
    for plant in (SpillConfig(latency=3, ripple_amp=1.4), SpillConfig(latency=1, ripple_amp=0.7)):
        s, a = _logged(plant)  # the same seeds: the same per-spill ripple factors
        result = identify_machine(s, a, SpillConfig(), params, max_lines=0)
        assert result.machine.latency == plant.latency
        assert result.latency_posterior[plant.latency] > 0.9
        scale = result.estimates["ripple_amp"]
        assert scale.lo <= plant.ripple_amp <= scale.hi
        found.append(scale.value)
    assert 1.6 < found[0] / found[1] < 2.4  # twice the ripple, twice the scale


def test_open_loop_spills_leave_the_latency_unidentified() -> None:
    spills = SpillBatch.draw(range(2), SpillConfig(latency=3))
    from spill_hls.controllers.baselines import OpenLoop

    with torch.no_grad():
        res = run_loop(OpenLoop(), spills)
    params = load_model_with_payload("builtin:observer")[0].params
    s = res.intensity.double().numpy()
    result = identify_machine(s, 0 * s, SpillConfig(), params, open_loop=True, max_lines=0)
    assert not result.estimates["latency"].identified
    assert any("not identifiable" in w for w in result.warnings)


def test_identify_cli_writes_a_machine_the_toolchain_reads(tmp_path, capsys) -> None:
    log, machine = tmp_path / "log.h5", tmp_path / "machine.json"
    code, out, err = run_cli(
        capsys,
        "simulate",
        "--spills",
        "2",
        "--controller",
        "builtin:pid",
        "--plant",
        "latency=3",
        "--record",
        log,
    )
    assert code == 0, err
    code, out, err = run_cli(capsys, "identify", log, "-o", machine, "--max-lines", "0")
    assert code == 0, err
    assert "latency" in out and "wrote" in out
    assert parse_plant(str(machine)).latency == 3
    assert json.loads(machine.read_text())["identification"]["spills"] == [0, 1]
    code, out, err = run_cli(capsys, "identify", log, "-o", machine, "--max-lines", "0")
    assert code == 2 and "exists" in err
    code, out, err = run_cli(capsys, "identify", tmp_path / "nothing.h5")
    assert code == 2 and err.startswith("error:") and err.count("\n") == 1
