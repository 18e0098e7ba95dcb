"""The harmonic observer: causal, replays the plant's actuator exactly, beats the PID, round-trips."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import torch
from _cli import run_cli

from spill_hls.artifact import load_model_with_payload, save_model
from spill_hls.controllers import HarmonicObserver, ObserverParams, ObserverResidual, PIDController
from spill_hls.controllers.observer import ObserverHypotheses, line_grid
from spill_hls.loop import run_loop
from spill_hls.sim import SpillBatch, SpillConfig, SpillModel
from spill_hls.sim.model import transit_cycle_system
from spill_hls.sim.sets import evaluation_seeds, training_seeds
from spill_hls.training.observer_tune import (
    ObserverTuneConfig,
    Randomization,
    coordinate_search,
    initial_e_prior,
    train_observer,
)

CFG = SpillConfig()
torch.set_num_threads(1)  # the loop is small ops: threads only add synchronisation (tune_threads)


def test_transit_cycle_system_conserves_the_beam() -> None:
    a, b, h, d = transit_cycle_system(CFG)
    c = np.zeros(a.shape[0])
    exits = 0.0
    for _ in range(2000):  # a constant release of R_nom per cycle
        exits += (h @ c + float(d) * CFG.r_nom) * CFG.r_nom
        c = a @ c + b * CFG.r_nom
    assert math.isclose(exits + c.sum(), 2000 * CFG.r_nom, rel_tol=1e-9)
    assert math.isclose(h @ c + float(d) * CFG.r_nom, 1.0, rel_tol=1e-6)  # steady state s = 1


def test_observer_is_causal() -> None:
    """Two intensity histories equal up to tick K give the same actions up to K."""
    gen = torch.Generator().manual_seed(0)
    s1 = 1.0 + 0.5 * torch.randn(3, 60, generator=gen, dtype=torch.float64)
    s2 = s1.clone()
    s2[:, 31:] += 0.7
    spills = SpillBatch.draw(training_seeds(3), CFG, dtype=torch.float64)
    actions = []
    for s in (s1, s2):
        obs = HarmonicObserver(CFG)
        obs.reset(spills)
        actions.append(torch.stack([obs.step(s[:, k]) for k in range(60)], 1))
    assert torch.equal(actions[0][:, :31], actions[1][:, :31])
    assert not torch.equal(actions[0][:, 31:], actions[1][:, 31:])


def test_action_gain_scales_the_predicted_correction() -> None:
    """action_gain multiplies the correction of the predicted ripple (the nowcast is apart): on
    the same samples and applied actions, a gain of 0.5 proposes half the action; out of (0, 2]
    it is refused."""
    gen = torch.Generator().manual_seed(1)
    s = 1.0 + 0.3 * torch.randn(3, 40, generator=gen, dtype=torch.float64)
    spills = SpillBatch.draw(training_seeds(3), CFG, dtype=torch.float64)
    full, half = (HarmonicObserver(CFG, ObserverParams(nowcast=0.0, action_gain=g)) for g in (1.0, 0.5))
    for obs in (full, half):
        obs.reset(spills)
    for k in range(40):
        a_full, a_half = full.propose(s[:, k]), half.propose(s[:, k])
        assert torch.allclose(a_half, 0.5 * a_full, rtol=1e-12, atol=1e-12)
        applied = torch.full((3,), 0.1 * k, dtype=torch.float64)
        full.commit(applied)
        half.commit(applied)
    assert float(a_full.abs().max()) > 0.1  # it acts
    for bad in (0.0, 2.5, math.nan):
        with pytest.raises(ValueError, match="action_gain"):
            ObserverParams(action_gain=bad)


def test_observer_replays_the_plants_actuator_exactly() -> None:
    """The screened current the observer replays is the plant's, bit for bit (float64)."""
    spills = SpillBatch.draw(training_seeds(4), replace(CFG, clip=5.0), dtype=torch.float64)
    model = SpillModel.for_spills(spills)
    state = model.initial_state(spills)
    obs = HarmonicObserver(spills.config)
    obs.reset(spills)
    action = torch.zeros(4, dtype=torch.float64)
    for _ in range(50):
        s = model.step(state, action)
        assert torch.equal(obs._act.i_f, state.i_f) if obs._k else True
        action = obs.step(s)
        assert torch.equal(obs._i_f_end[:, 0], state.i_f[0])


def test_observer_far_ahead_of_the_pid() -> None:
    spills = SpillBatch.draw(evaluation_seeds(24), CFG)
    with torch.no_grad():
        obs = run_loop(HarmonicObserver(CFG), spills).sdf.mean().item()
        pid = run_loop(PIDController(0.0, 0.35, 0.2), spills).sdf.mean().item()
    assert obs > 0.85 and obs > pid + 0.12, (obs, pid)


def test_observer_refuses_spills_of_another_config_unless_asked() -> None:
    spills = SpillBatch.draw(training_seeds(2), replace(CFG, latency=3))
    obs = HarmonicObserver(CFG)
    with pytest.raises(ValueError, match=r"another SpillConfig.*\(latency differ\)"):
        obs.reset(spills)
    obs.strict = False
    with torch.no_grad():
        assert torch.isfinite(run_loop(obs, spills).sdf).all()


def test_observer_params_are_validated() -> None:
    with pytest.raises(ValueError, match="bank"):
        ObserverParams(bank=0)
    with pytest.raises(ValueError, match="finite"):
        ObserverParams(drift=float("nan"))
    with pytest.raises(ValueError, match="forget"):
        ObserverParams(forget=1.5)


def test_observer_round_trips_through_model_pt(tmp_path) -> None:
    obs = HarmonicObserver(replace(CFG, f_screen=2500.0), ObserverParams(bank=3, drift=0.02))
    path = save_model(tmp_path / "obs.pt", obs, {"method": "test"})
    back, payload = load_model_with_payload(path)
    assert payload["kind"] == "observer" and isinstance(back, HarmonicObserver)
    assert back.config == obs.config and back.params == obs.params
    spills = SpillBatch.draw(training_seeds(3), obs.config)
    with torch.no_grad():
        assert torch.equal(run_loop(obs, spills).action, run_loop(back, spills).action)


def test_residual_starts_near_the_observer_and_trains() -> None:
    spills = SpillBatch.draw(training_seeds(3), CFG)
    obs = HarmonicObserver(CFG, ObserverParams(bank=1))
    res = ObserverResidual(HarmonicObserver(CFG, ObserverParams(bank=1)), hidden=4, head_scale=0.0)
    with torch.no_grad():
        base = run_loop(obs, spills).action
    out = run_loop(res, spills)
    assert torch.allclose(out.action, base, atol=2e-3)  # float32 rounding of the applied action
    (1.0 - out.sdf.mean()).backward()
    assert res.cell.weight_hh.grad is not None and res.head.weight.grad.abs().sum() > 0


def test_coordinate_search_steps_the_action_gain_finely() -> None:
    """The action's gain is searched with its own factors near 1 (FINE_FACTORS): from 1 the search
    reaches 0.96, where the coarse factors given would only offer 0.5 and 2."""

    def score(p: ObserverParams) -> float:
        return -((p.action_gain - 0.96) ** 2)

    best, _, history = coordinate_search(
        score, ObserverParams(), names=("action_gain",), factors=(0.5, 2.0), rounds=1
    )
    assert best.action_gain == pytest.approx(0.96)
    assert sorted(h["action_gain"] for h in history[1:]) == pytest.approx([0.96, 0.98, 1.02])


def test_e_prior_is_the_training_spills_initial_beam() -> None:
    mean, std = initial_e_prior(training_seeds(50), CFG)
    assert math.exp(-CFG.c0) <= mean < 0.07 and 0.0 < std < 0.03


def test_coordinate_search_keeps_what_improves() -> None:
    target = {"drift": 0.04, "gate": 0.018}

    def score(p: ObserverParams) -> float:
        return -sum((math.log(getattr(p, k) / v)) ** 2 for k, v in target.items())

    start = ObserverParams(drift=0.01, gate=0.009)
    best, value, history = coordinate_search(
        score, start, names=("drift", "gate"), factors=(0.5, 2.0), rounds=3
    )
    assert best.drift == pytest.approx(0.04) and best.gate == pytest.approx(0.018)
    assert value == pytest.approx(0.0) and len(history) > 1


def test_cli_train_evaluate_simulate_observer(capsys, tmp_path) -> None:
    out = tmp_path / "obs.pt"

    def cli(*args: str) -> subprocess.CompletedProcess[str]:
        """`spill-hls ARGS` in this process (the CLI's contract is the same; no interpreter start)."""
        code, stdout, stderr = run_cli(capsys, *args)
        return subprocess.CompletedProcess(list(args), code, stdout, stderr)

    r = cli(
        "train",
        "observer",
        "--train-spills",
        "3",
        "--rounds",
        "1",
        "--val-spills",
        "3",
        "--quiet",
        "-o",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    assert "OBSERVER" in r.stdout and out.is_file()
    _, payload = load_model_with_payload(out)
    assert payload["provenance"]["command"].startswith("spill-hls train observer --train-spills 3")
    r = cli("evaluate", str(out), "--spills", "4")
    assert r.returncode == 0 and "SDF on 4 evaluation spills" in r.stdout, r.stderr
    r = cli("simulate", "--spills", "3", "--controller", str(out))
    assert r.returncode == 0 and str(out) in r.stdout, r.stderr
    r = cli("simulate", "--spills", "3", "--controller", "builtin:nope")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no built-in model" in r.stderr
    r = cli("train", "observer", "--train-spills", "3", "--rounds", "21", "-o", str(tmp_path / "x.pt"))
    assert r.returncode == 2 and "--rounds" in r.stderr
    # --init --rounds 0: the model's constants as they are, with the hypotheses given
    again = tmp_path / "again.pt"
    spec = "latency=0,1 line=80,100"
    r = cli(
        *("train", "observer", "--init", str(out), "--rounds", "0", "--hypotheses", spec),
        *("--train-spills", "2", "--val-spills", "2", "--quiet", "-o", str(again)),
    )
    assert r.returncode == 0, r.stderr
    first, back = load_model_with_payload(out)[0], load_model_with_payload(again)[0]
    assert back.params == first.params and back.hypotheses.line == (80.0, 100.0)
    assert back.hypotheses.latency == (0, 1) and "unmodelled line" in r.stdout
    other = save_model(tmp_path / "l3.pt", HarmonicObserver(replace(CFG, latency=3)))
    r = cli("train", "observer", "--init", str(other), "--rounds", "0", "-o", str(tmp_path / "o.pt"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "latency differ" in r.stderr, r.stderr
    r = cli("train", "gru", "--init", str(out), "-o", str(tmp_path / "g.pt"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--init must be a gru model" in r.stderr


def test_cli_evaluate_of_an_observer_built_for_another_config_is_one_line(tmp_path) -> None:
    path = save_model(tmp_path / "l3.pt", HarmonicObserver(replace(CFG, latency=3)))
    r = subprocess.run(
        [sys.executable, "-m", "spill_hls", "evaluate", str(path), "--spills", "2"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "latency differ" in r.stderr, r.stderr


# --- the self-calibrating observer (machine hypotheses) ----------------------------------------


def test_hypotheses_are_validated_and_fixed_by_default() -> None:
    assert ObserverHypotheses().fixed and ObserverHypotheses(latency=[0]).fixed
    assert not ObserverHypotheses(latency=(0, 1)).fixed
    assert ObserverHypotheses(latency=(0, 1), slow_fraction=(0.7, 1.0, 1.3)).count == 6
    with pytest.raises(ValueError, match="latency"):
        ObserverHypotheses(latency=(0, 0))
    with pytest.raises(ValueError, match="slow_fraction"):
        ObserverHypotheses(slow_fraction=(0.0, 1.0))
    with pytest.raises(ValueError, match="machine_temper"):
        ObserverHypotheses(machine_temper=-1.0)
    with pytest.raises(ValueError, match="latency"):  # latency 2 - 2 = 0 is no machine
        HarmonicObserver(CFG, hypotheses=ObserverHypotheses(latency=(-2, 0)))
    # a fixed observer's model.pt is what it was before the hypotheses existed
    assert "hypotheses" not in HarmonicObserver(CFG).hyperparameters()


def test_one_machine_hypothesis_is_the_observer_built_for_that_machine() -> None:
    """Hypotheses go through the model's own functions with changed SpillConfig fields: a single
    hypothesis 'latency + 1, slow share x 1.3' acts exactly like the observer built for it."""
    other = replace(CFG, latency=CFG.latency + 1, slow_fraction=CFG.slow_fraction * 1.3)
    spills = SpillBatch.draw(training_seeds(3), other)
    one = HarmonicObserver(
        CFG, ObserverParams(bank=3), hypotheses=ObserverHypotheses(latency=(1,), slow_fraction=(1.3,))
    )
    one.strict = False
    built = HarmonicObserver(other, ObserverParams(bank=3))
    with torch.no_grad():
        assert torch.equal(run_loop(one, spills).action, run_loop(built, spills).action)


def test_every_actuator_hypothesis_replays_its_machine_exactly() -> None:
    """Each latency hypothesis's screened current is its own plant's, bit for bit (float64)."""
    hyp = ObserverHypotheses(latency=(0, 1), slow_fraction=(1.0, 1.3))
    obs = HarmonicObserver(CFG, ObserverParams(bank=3), hypotheses=hyp)
    obs.strict = False
    runs = []
    for lat in (CFG.latency, CFG.latency + 1):
        spills = SpillBatch.draw(training_seeds(2), replace(CFG, latency=lat), dtype=torch.float64)
        model = SpillModel.for_spills(spills)
        runs.append((model, model.initial_state(spills)))
    obs.reset(SpillBatch.draw(training_seeds(2), CFG, dtype=torch.float64))
    assert len(obs._acts) == 2 and obs._ng == 4 and obs._x.shape[1] == 12
    action = torch.zeros(2, dtype=torch.float64)
    for k in range(40):
        for model, state in runs:
            s = model.step(state, action)
        for (_, state), act in zip(runs, obs._acts, strict=True):
            assert torch.equal(act.i_f, state.i_f) or k == 0
        action = obs.step(s)


def test_self_calibrating_observer_survives_a_longer_latency() -> None:
    spills = SpillBatch.draw(evaluation_seeds(12), replace(CFG, latency=CFG.latency + 1))
    fixed = HarmonicObserver(CFG)
    adaptive = HarmonicObserver(CFG, hypotheses=ObserverHypotheses(latency=(0, 1)))
    fixed.strict = adaptive.strict = False
    with torch.no_grad():
        f = run_loop(fixed, spills).sdf.mean().item()
        a = run_loop(adaptive, spills).sdf.mean().item()
    assert a > 0.75 and a > f + 0.2, (a, f)


def test_self_calibrating_observer_round_trips_through_model_pt(tmp_path) -> None:
    hyp = ObserverHypotheses(latency=(0, 1), slow_fraction=(0.7, 1.0), machine_temper=0.05)
    obs = HarmonicObserver(CFG, ObserverParams(bank=1), hypotheses=hyp)
    back, payload = load_model_with_payload(save_model(tmp_path / "a.pt", obs, {"method": "test"}))
    assert payload["hyperparameters"]["hypotheses"]["latency"] == [0, 1]
    assert back.hypotheses == hyp and "4 machine hypotheses" in back.summary()
    spills = SpillBatch.draw(training_seeds(2), CFG)
    with torch.no_grad():
        assert torch.equal(run_loop(obs, spills).action, run_loop(back, spills).action)


def test_line_hypotheses_are_validated_and_make_the_observer_self_calibrating() -> None:
    assert not ObserverHypotheses(line=(90.0,)).fixed
    for bad, why in (
        ({"line": (-5.0,)}, "line must"),
        ({"line": (90.0, 90.0)}, "line must"),
        ({"line_prior": 1.0}, "line_prior"),
        ({"line_scale": 0.0}, "line_scale"),
        ({"line_temper": 11.0}, "line_temper"),
        ({"line_bank": 0}, "line_bank"),
    ):
        with pytest.raises(ValueError, match=why):
            ObserverHypotheses(**bad)
    with pytest.raises(ValueError, match="modelled harmonic"):
        HarmonicObserver(CFG, hypotheses=ObserverHypotheses(line=(120.5,)))


def test_line_hypotheses_find_a_line_the_model_lacks() -> None:
    """A machine with a 90 Hz line the model lacks: the candidates beside it (80 and 100 Hz)
    take the posterior and the observer gains; without the line the candidates cost nothing."""
    hyp = ObserverHypotheses(line=(40.0, 80.0, 100.0, 200.0), line_prior=0.5, line_bank=1)
    lined = replace(CFG, harmonics=tuple(sorted((*CFG.harmonics, 90.0))))
    plain = HarmonicObserver(CFG, ObserverParams(bank=3))
    mixed = HarmonicObserver(CFG, ObserverParams(bank=3), hypotheses=hyp)
    plain.strict = mixed.strict = False
    assert mixed.line_posterior is None and "4 candidate frequencies 40-200 Hz" in mixed.summary()
    with torch.no_grad():
        gain = {}
        for name, cfg in (("nominal", CFG), ("line", lined)):
            spills = SpillBatch.draw(evaluation_seeds(10), cfg)
            gain[name] = run_loop(mixed, spills).sdf.mean().item() - run_loop(plain, spills).sdf.mean().item()
            if name == "line":
                posterior = mixed.line_posterior.mean(0)
    assert gain["line"] > 0.008 and gain["nominal"] > -0.003, gain
    assert posterior[1] + posterior[2] > 0.9, posterior


def test_line_grid_skips_the_modelled_harmonics() -> None:
    grid = line_grid(CFG, 20.0, 200.0, 20.0)
    assert grid == (20.0, 40.0, 80.0, 100.0, 140.0, 160.0, 200.0)
    HarmonicObserver(CFG, hypotheses=ObserverHypotheses(line=grid))  # every candidate accepted


def test_line_hypotheses_round_trip_through_model_pt(tmp_path) -> None:
    hyp = ObserverHypotheses(latency=(0, 1), line=(80.0, 100.0), line_prior=0.2, line_bank=1)
    obs = HarmonicObserver(CFG, ObserverParams(bank=1), hypotheses=hyp)
    back, payload = load_model_with_payload(save_model(tmp_path / "l.pt", obs, {"method": "test"}))
    assert payload["hyperparameters"]["hypotheses"]["line"] == [80.0, 100.0]
    assert back.hypotheses == hyp and len(back.line_observers) == 2
    spills = SpillBatch.draw(training_seeds(2), CFG)
    with torch.no_grad():
        assert torch.equal(run_loop(obs, spills).action, run_loop(back, spills).action)


def test_randomization_draws_valid_machines_and_the_search_scores_all_of_them() -> None:
    rnd = Randomization(
        factors=(("slow_fraction", (0.7, 1.3)), ("f_screen", (0.7, 1.5))),
        choices=(("latency", (2, 3)),),
        configs=4,
        seed=1,
    )
    machines = rnd.draw(CFG)
    assert machines == rnd.draw(CFG) and sorted(m.latency for m in machines) == [2, 2, 3, 3]
    assert all(0.35 <= m.slow_fraction <= 0.65 and 1400 <= m.f_screen <= 3000 for m in machines)
    with pytest.raises(ValueError, match="randomise"):
        Randomization(factors=(("c0", (0.9, 1.1)),))
    tune = ObserverTuneConfig(
        train_spills=2,
        rounds=1,
        factors=(2.0,),
        val_spills=1,
        start=ObserverParams(bank=1),
        hypotheses=ObserverHypotheses(latency=(0, 1)),
        randomize=Randomization(choices=(("latency", (2, 3)),), configs=2),
    )
    result = train_observer(tune, progress=False)
    prov = result.provenance
    assert prov["machines"] == [{}, {"latency": 3}]
    assert prov["training"]["randomize"]["choices"] == {"latency": [2.0, 3.0]}
    assert result.controller.hypotheses.latency == (0, 1) and 0.0 < prov["validation_sdf"] <= 1.0


def test_cli_refuses_bad_hypotheses_and_randomisations_in_one_line(tmp_path, capsys) -> None:
    out = str(tmp_path / "x.pt")
    for args, why in (
        (("observer", "--hypotheses", "latency=0.5"), "whole cycles"),
        (("observer", "--hypotheses", "latency=0,1 colour=2"), "unknown field"),
        (("observer", "--hypotheses", "line=400:20:20"), "0 < LO <= HI"),
        (("observer", "--hypotheses", "line=20:400:20 line_bank=1.5"), "whole number"),
        (("observer", "--hypotheses", "line=60"), "modelled harmonic"),
        (("observer", "--randomize", "c0=0.9:1.1"), "cannot randomise"),
        (
            ("observer", "--randomize", "latency=2|3", "--machines", "9", "--train-spills", "4"),
            "more than --train-spills",
        ),
        (("pid-grid", "--hypotheses", "latency=0,1"), "for train observer"),
    ):
        code, _, err = run_cli(capsys, "train", *args, "-o", out)  # in-process: no torch import each
        assert code == 2 and err.count("\n") == 1 and why in err, (args, err)


def test_shipped_self_calibrating_observer_with_residual_is_the_shipped_observers() -> None:
    """builtin:observer-adaptive-gru16: train observer-gru on builtin:observer-adaptive, whose
    machine hypotheses it keeps; it runs on a machine one cycle slower than modelled."""
    ctl, payload = load_model_with_payload("builtin:observer-adaptive-gru16")
    base = load_model_with_payload("builtin:observer-adaptive")[0]
    prov = payload["provenance"]
    assert isinstance(ctl, ObserverResidual) and ctl.observer.hypotheses == base.hypotheses
    assert ctl.observer.params == base.params
    assert prov["command"].startswith("spill-hls train observer-gru ")
    assert "--base builtin:observer-adaptive " in prov["command"]
    ctl.observer.strict = False
    with torch.no_grad():
        sdf = run_loop(ctl, SpillBatch.draw(training_seeds(2), replace(CFG, latency=3))).sdf
    assert torch.isfinite(sdf).all()


def test_shipped_self_calibrating_observer_was_trained_by_the_projects_command() -> None:
    obs, payload = load_model_with_payload("builtin:observer-adaptive")
    prov = payload["provenance"]
    assert isinstance(obs, HarmonicObserver) and not obs.hypotheses.fixed
    assert obs.config == CFG and obs.hypotheses.latency == (0, 1)
    assert prov["command"].startswith("spill-hls train observer ") and "--randomize" in prov["command"]
    assert len(prov["machines"]) == prov["training"]["randomize"]["configs"] > 1
    obs.strict = False
    with torch.no_grad():
        sdf = run_loop(obs, SpillBatch.draw(training_seeds(2), replace(CFG, latency=3))).sdf
    assert torch.isfinite(sdf).all()


def test_shipped_line_observer_is_the_self_calibrating_one_with_line_hypotheses() -> None:
    """builtin:observer-adaptive-lines: builtin:observer-adaptive's constants and machine
    hypotheses (train observer --init ... --rounds 0) plus one unmodelled line every 20 Hz."""
    obs, payload = load_model_with_payload("builtin:observer-adaptive-lines")
    base = load_model_with_payload("builtin:observer-adaptive")[0]
    prov = payload["provenance"]
    assert obs.params == base.params and obs.hypotheses.replace(line=()) == base.hypotheses.replace(
        line_prior=obs.hypotheses.line_prior, line_temper=obs.hypotheses.line_temper
    )
    assert obs.hypotheses.line[:4] == (20.0, 40.0, 80.0, 100.0) and max(obs.hypotheses.line) == 400.0
    assert not set(obs.hypotheses.line) & set(CFG.harmonics)
    assert prov["command"].startswith("spill-hls train observer --init builtin:observer-adaptive ")
    assert "--rounds 0" in prov["command"] and "line=20:400:20" in prov["command"]
    ctl, payload = load_model_with_payload("builtin:observer-adaptive-lines-gru16")
    command = payload["provenance"]["command"]
    assert isinstance(ctl, ObserverResidual) and ctl.observer.hypotheses == obs.hypotheses
    assert "--base builtin:observer-adaptive-lines " in command
    assert "--init builtin:observer-adaptive-gru16 " in command


def test_a_residual_moves_onto_another_observer_with_its_weights(tmp_path) -> None:
    """train observer-gru --base B --init R: R's GRU weights on observer B (here: with lines)."""
    from spill_hls.training.supervised import SLConfig, train_supervised

    small = ObserverParams(bank=1)
    res = ObserverResidual(HarmonicObserver(CFG, small), hidden=4)
    init = save_model(tmp_path / "r.pt", res, {"method": "test"})
    base = save_model(
        tmp_path / "b.pt",
        HarmonicObserver(CFG, small, hypotheses=ObserverHypotheses(line=(90.0,), line_bank=1)),
    )
    cfg = SLConfig(
        kind="observer-gru",
        hidden=4,
        base=str(base),
        init=str(init),
        train_spills=2,
        steps=1,
        batch=2,
        lr=1e-12,
        val_spills=2,
        truncate=5,
        loss="sdf",
    )
    moved = train_supervised(cfg, progress=False).controller
    assert moved.observer.hypotheses.line == (90.0,)
    for name, w in res.state_dict().items():
        assert torch.allclose(moved.state_dict()[name], w, atol=1e-9), name
