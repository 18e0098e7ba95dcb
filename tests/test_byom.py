"""Bring your own model: a user's GRU, dilated causal Conv1d stack and MLP (their own layer names),
through spill_hls.from_torch and `spill-hls import torch` (torch.export and TorchScript files), a
Stable-Baselines3 PPO policy through `spill-hls import sb3`, and the generated project's own
bit-exact ctest."""

from __future__ import annotations

import json
import shutil
import subprocess
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from tests._cli import one_error_line, run_cli
from torch import nn

import spill_hls
from spill_hls.artifact import load_model, save_model
from spill_hls.convert.torch_import import CHECK_TOLERANCE, check_equal, graph_of, parse_inputs
from spill_hls.errors import SpillHlsError

# ----- the user's modules, written as a user would


class Recurrent(nn.Module):
    """nn.GRU + a Linear head on (batch, time, [error, previous action])."""

    def __init__(self, n_in: int = 1, hidden: int = 6) -> None:
        super().__init__()
        self.rnn = nn.GRU(n_in, hidden, batch_first=True)
        self.readout = nn.Linear(hidden, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.readout(self.rnn(x)[0])


class Dilated(nn.Module):
    """Causal Conv1d stack on (batch, channels, time): left padding, a chomped padded conv, a residual."""

    def __init__(self) -> None:
        super().__init__()
        self.first = nn.Conv1d(1, 4, 3, dilation=1)
        self.second = nn.Conv1d(4, 4, 3, dilation=2, padding=4)
        self.out = nn.Linear(4, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.relu(self.first(F.pad(x, (2, 0))))
        z = torch.relu(self.second(y)[:, :, :-4]) + y
        return self.out(z.transpose(1, 2))


class Window(nn.Module):
    """An MLP on [8 errors, previous action] per tick, clamped."""

    def __init__(self, n_in: int = 9) -> None:
        super().__init__()
        self.body = nn.Sequential(nn.Linear(n_in, 12), nn.ReLU(), nn.Linear(12, 12), nn.Hardtanh(-2, 2))
        self.act = nn.Linear(12, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.clamp(self.act(self.body(x)), -20.0, 20.0)


def _scaled(module: nn.Module, last: str, gain: float) -> nn.Module:
    """The module with its last layer scaled, so its actions are amperes (a trained net's size)."""
    torch.manual_seed(0)
    m = module
    for p in m.parameters():
        nn.init.uniform_(p, -0.5, 0.5)
    with torch.no_grad():
        for p in getattr(m, last).parameters():
            p.mul_(gain)
    return m.eval()


CASES = {
    "gru": (lambda: _scaled(Recurrent(), "readout", 4.0), "error", (3, 20, 1)),
    "conv": (lambda: _scaled(Dilated(), "out", 4.0), "error", (3, 1, 20)),
    "mlp": (lambda: _scaled(Window(), "act", 1.0), "error,prev_action,history=8", (5, 9)),
}


def _errors(batch: int = 4, ticks: int = 40) -> torch.Tensor:
    return 0.3 * torch.randn(batch, ticks, generator=torch.Generator().manual_seed(1), dtype=torch.float64)


def _stepped(c, e: torch.Tensor) -> torch.Tensor:
    c = c.double()
    c.reset_state(e.shape[0], torch.device("cpu"), torch.float64)
    with torch.no_grad():
        return torch.stack([c.step_error(e[:, t]) for t in range(e.shape[1])], 1)


@pytest.mark.parametrize("case", ["gru", "conv"])
def test_float_forward_equals_the_sequence_module(case):
    make, inputs, _ = CASES[case]
    m = make().double()
    c = spill_hls.from_torch(m, inputs)
    e = _errors()
    with torch.no_grad():
        x = e.unsqueeze(-1) if case == "gru" else e.unsqueeze(1)
        want = m(x).reshape(e.shape)
    assert float((_stepped(c, e) - want).abs().max()) <= 1e-6


def test_float_forward_equals_the_window_mlp_with_its_previous_action():
    """Built here from the errors and the controller's own limited actions, tick by tick."""
    make, inputs, _ = CASES["mlp"]
    m = make().double()
    c = spill_hls.from_torch(m, inputs).double()
    e = _errors()
    got = _stepped(c, e)
    window, prev = (
        torch.zeros(e.shape[0], 8, dtype=torch.float64),
        torch.zeros(e.shape[0], 1, dtype=torch.float64),
    )
    with torch.no_grad():
        for t in range(e.shape[1]):
            window = torch.cat([window[:, 1:], e[:, t : t + 1]], 1)
            a = m(torch.cat([window, prev], 1))[:, 0]
            assert float((got[:, t] - a).abs().max()) <= 1e-6
            prev = a.clamp(-80, 80).unsqueeze(1)


def test_the_check_refuses_a_graph_that_differs_from_the_module():
    """The guard behind every import: a controller one weight away from the module fails it."""
    m = CASES["gru"][0]()
    c, layout = graph_of(m, parse_inputs("error"))
    assert check_equal(m, c, layout) <= CHECK_TOLERANCE
    with torch.no_grad():
        c.module("readout", nn.Linear).bias.add_(1e-3)
    assert check_equal(m, c, layout) > CHECK_TOLERANCE


def _export(m: nn.Module, shape: tuple[int, ...], path: Path) -> Path:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.export.save(torch.export.export(m, (torch.zeros(*shape),)), str(path))
    return path


def _verify(capsys, project: Path) -> dict:
    code, out, err = run_cli(capsys, "verify", project, "--spills", "40", "--csim-spills", "4", "--json")
    assert code == 0, err[-2000:]
    return json.loads(out)


@pytest.mark.parametrize("case", sorted(CASES))
def test_import_convert_verify_bit_exact(tmp_path, capsys, case):
    """torch.export file -> `spill-hls import torch` -> convert -> verify: bit-exact, SDF loss <= 0.002."""
    make, inputs, shape = CASES[case]
    m = make()
    pt2 = _export(m, shape, tmp_path / f"{case}.pt2")
    code, out, err = run_cli(capsys, "import", "torch", pt2, "--inputs", inputs, "-o", tmp_path / "m.pt")
    assert code == 0, err
    assert "torch.export program" in out
    # the model file's float forward is the module's
    ref = spill_hls.from_torch(m, inputs)
    e = _errors()
    assert float((_stepped(load_model(tmp_path / "m.pt"), e) - _stepped(ref, e)).abs().max()) <= 1e-6
    code, _, err = run_cli(capsys, "convert", tmp_path / "m.pt", "-o", tmp_path / "hls")
    assert code == 0, err
    report = _verify(capsys, tmp_path / "hls")
    assert report["bit_exact"] and report["csim_checked"]
    assert abs(report["sdf_loss_mean"]) <= 0.002


def test_torchscript_file_imports(tmp_path, capsys):
    m = CASES["conv"][0]()
    torch.jit.script(m).save(str(tmp_path / "ts.pt"))
    code, out, err = run_cli(
        capsys, "import", "torch", tmp_path / "ts.pt", "--inputs", "error", "-o", tmp_path / "m.pt"
    )
    assert code == 0, err
    assert "TorchScript" in out
    e = _errors()
    want = _stepped(spill_hls.from_torch(m, "error"), e)
    assert float((_stepped(load_model(tmp_path / "m.pt"), e) - want).abs().max()) <= 1e-6


# ----- refusals: one line, naming the layer and what is supported


class WithTanh(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.fc = nn.Linear(1, 4)
        self.squash = nn.Tanh()
        self.head = nn.Linear(4, 1)

    def forward(self, x):
        return self.head(self.squash(self.fc(x)))


class WithLSTM(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.memory = nn.LSTM(1, 4, batch_first=True)
        self.head = nn.Linear(4, 1)

    def forward(self, x):
        return self.head(self.memory(x)[0])


class NotCausal(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.conv = nn.Conv1d(1, 2, 3, padding=1)
        self.head = nn.Linear(2, 1)

    def forward(self, x):
        return self.head(self.conv(x).transpose(1, 2))


@pytest.mark.parametrize(
    ("module", "named"),
    [
        (WithTanh(), "layer 'squash' (Tanh) is not supported"),
        (WithLSTM(), "layer 'memory' (LSTM) is not supported"),
        (NotCausal(), "layer 'conv' (Conv1d) is not causal"),
    ],
)
def test_unsupported_layers_are_refused_naming_them(module, named):
    with pytest.raises(SpillHlsError) as exc:
        spill_hls.from_torch(module, "error")
    text = str(exc.value)
    assert named in text and "supported: nn.Linear, one-layer nn.GRU" in text and "\n" not in text


def test_files_that_are_no_network_get_the_way_forward(tmp_path, capsys):
    m = Recurrent()
    torch.save(m.state_dict(), tmp_path / "state.pt")
    torch.jit.script(m).save(str(tmp_path / "ts.pt"))
    line = one_error_line(
        capsys, "import", "torch", tmp_path / "state.pt", "--inputs", "error", "-o", tmp_path / "x.pt"
    )
    assert "a state_dict (6 tensors) holds no architecture" in line and "from_torch" in line
    for f in ("state.pt", "ts.pt"):
        line = one_error_line(capsys, "convert", tmp_path / f, "-o", tmp_path / "out")
        assert "spill-hls import torch" in line
    line = one_error_line(
        capsys, "import", "torch", tmp_path / "ts.pt", "--inputs", "error,prev", "-o", tmp_path / "x.pt"
    )
    assert "unknown input 'prev'" in line
    (tmp_path / "x.pt").write_bytes(b"mine")
    line = one_error_line(
        capsys, "import", "torch", tmp_path / "ts.pt", "--inputs", "error", "-o", tmp_path / "x.pt"
    )
    assert "pass --force" in line and (tmp_path / "x.pt").read_bytes() == b"mine"


# ----- the generated project checks its own raw words


def test_project_ctest_checks_every_raw_word(tmp_path, capsys):
    if shutil.which("cmake") is None or shutil.which("ctest") is None:
        pytest.skip("cmake/ctest not installed")
    c = spill_hls.from_torch(CASES["mlp"][0](), CASES["mlp"][1])
    save_model(tmp_path / "m.pt", c)
    code, _, err = run_cli(capsys, "convert", tmp_path / "m.pt", "-o", tmp_path / "p")
    assert code == 0, err
    raw = tmp_path / "p" / "tb_data" / "expected_raw.txt"
    lines = raw.read_text().splitlines()
    assert "# kind raw" in lines and len([ln for ln in lines if not ln.startswith("#")]) == 20 * 430
    build = tmp_path / "p" / "build"
    subprocess.run(["cmake", "-S", tmp_path / "p", "-B", build], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", build], check=True, capture_output=True)

    def ctest() -> subprocess.CompletedProcess:
        return subprocess.run(
            ["ctest", "--test-dir", build, "-R", "csim_bit_exact"], capture_output=True, text=True
        )

    ok = ctest()
    assert ok.returncode == 0 and "100% tests passed" in ok.stdout, ok.stdout
    at = next(i for i, ln in enumerate(lines) if not ln.startswith("#")) + 1234
    lines[at] = str(int(lines[at]) + 1)
    raw.write_text("\n".join(lines) + "\n")
    bad = ctest()
    assert bad.returncode != 0, bad.stdout


# ----- Stable-Baselines3


def test_sb3_ppo_policy_imports_converts_and_verifies(tmp_path, capsys):
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    env = gym.make("spill_hls/Spill-v0", history=4)
    kwargs = {"net_arch": [8, 8], "activation_fn": nn.ReLU}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        agent = sb3.PPO(
            "MlpPolicy",
            env,
            n_steps=128,
            batch_size=64,
            n_epochs=1,
            policy_kwargs=kwargs,
            seed=0,
            device="cpu",
        )
        agent.learn(256)
    agent.save(tmp_path / "ppo")
    code, out, err = run_cli(capsys, "import", "sb3", tmp_path / "ppo.zip", "-o", tmp_path / "ppo.pt")
    assert code == 0, err
    c = load_model(tmp_path / "ppo.pt").double()
    # the controller's action = the policy's deterministic action on the env's observation window
    s = 1 + 0.2 * np.random.default_rng(0).standard_normal((3, 12))
    c.reset_state(3, torch.device("cpu"), torch.float64)
    with torch.no_grad():
        for t in range(12):
            got = c.step(torch.as_tensor(s[:, t])).numpy()
            window = np.ones((3, 4))
            recent = s[:, max(0, t - 3) : t + 1]
            window[:, 4 - recent.shape[1] :] = recent
            want, _ = agent.predict(window.astype(np.float32), deterministic=True)
            assert np.abs(got - want[:, 0]).max() <= 1e-4
    code, _, err = run_cli(capsys, "convert", tmp_path / "ppo.pt", "-o", tmp_path / "hls")
    assert code == 0, err
    report = _verify(capsys, tmp_path / "hls")
    assert report["bit_exact"] and abs(report["sdf_loss_mean"]) <= 0.002
    # the default Tanh actor is refused, saying how to train one that converts
    tanh = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=0, device="cpu")
    tanh.save(tmp_path / "tanh")
    line = one_error_line(capsys, "import", "sb3", tmp_path / "tanh.zip", "-o", tmp_path / "t.pt")
    assert "activation_fn=torch.nn.ReLU" in line


# ----- slips refused in one line (issue 33)


def test_a_precision_that_cannot_hold_the_signal_is_refused(tmp_path, capsys):
    """ap_fixed<6,16> (W and I swapped) converted with exit 0 and an output "clipped to +-0 A"."""
    line = one_error_line(
        capsys, "convert", "builtin:gru16", "--precision", "ap_fixed<6,16>", "-o", tmp_path / "p"
    )
    assert "cannot resolve the intensity" in line and not (tmp_path / "p").exists()
    cfg = tmp_path / "hls.yaml"
    cfg.write_text("Model:\n  Precision:\n    default: ap_fixed<16,6>\n    output: ap_fixed<4,12>\n")
    line = one_error_line(capsys, "convert", "builtin:gru16", "--config", cfg, "-o", tmp_path / "p")
    assert "output precision ap_fixed<4,12> cannot hold an action" in line


@pytest.mark.parametrize(
    ("argv", "why"),
    [
        (("pid-grid", "--hidden", "64"), "train pid-grid does not read --hidden"),
        (("pid-grid", "--rounds", "5"), "train pid-grid does not read --rounds"),
        (("gru", "--val-spills", "5"), "train gru does not read --val-spills (only observer does)"),
        (("observer-gru", "--val-spills", "4"), "does not read --val-spills"),
    ],
)
def test_train_refuses_an_option_its_method_does_not_read(tmp_path, capsys, argv, why):
    line = one_error_line(capsys, "train", *argv, "--train-spills", "2", "-o", tmp_path / "m.pt")
    assert why in line and not (tmp_path / "m.pt").exists()


def test_convert_requires_its_model(tmp_path, capsys):
    """`convert -o DIR` with the model forgotten converted builtin:gru16."""
    line = one_error_line(capsys, "convert", "-o", tmp_path / "p")
    assert "convert needs the model to convert" in line and not (tmp_path / "p").exists()


# ----- progress


class _Timed:
    """A stderr that records when each line arrives (not a terminal: plain lines)."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()
        self.lines: list[tuple[float, str]] = []
        self.text = ""

    def write(self, s: str) -> int:
        self.text += s
        self.lines += [(time.perf_counter() - self.t0, ln) for ln in s.splitlines() if ln]
        return len(s)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False


def test_verify_prints_its_header_first_then_progress_without_carriage_returns(tmp_path, capsys, monkeypatch):
    save_model(tmp_path / "m.pt", spill_hls.from_torch(CASES["mlp"][0](), CASES["mlp"][1]))
    assert run_cli(capsys, "convert", tmp_path / "m.pt", "-o", tmp_path / "p")[0] == 0
    err = _Timed()
    monkeypatch.setattr("sys.stderr", err)
    from spill_hls.cli import main

    argv = [
        "verify",
        str(tmp_path / "p"),
        "--spills",
        "6",
        "--csim-spills",
        "1",
        "--json",
        "--tolerance",
        "1",
    ]
    assert main(argv) == 0
    first_at, first = err.lines[0]
    assert first.startswith(f"spill-hls verify {tmp_path / 'p'}: 6 evaluation spills") and first_at < 2.0
    stages = [ln for _, ln in err.lines if ln.endswith(" ticks") or "done in" in ln]
    assert any("float model, 6 spills: 430 ticks" in ln for ln in stages)
    assert any("fixed point (emulator), 6 spills: done in" in ln for ln in stages)
    assert "\r" not in err.text
    json.loads(capsys.readouterr().out)  # stdout stays the one JSON object


# ----- the config reference


def test_config_reference_example_converts_and_hls4ml_keys_point_to_it(tmp_path, capsys):
    """docs/config.md's full example is a config convert takes; hls4ml's keys are refused toward it."""
    doc = (Path(__file__).parent.parent / "docs" / "config.md").read_text()
    example = doc.split("```yaml\n", 1)[1].split("```", 1)[0]
    (tmp_path / "hls.yaml").write_text(example)
    code, out, err = run_cli(
        capsys, "convert", "builtin:gru16", "--config", tmp_path / "hls.yaml", "-o", tmp_path / "p"
    )
    assert code == 0 and "warning" not in err, err
    assert "reuse 4 (W_ih) / 8 (W_hh)" in out
    (tmp_path / "h.yaml").write_text("Model:\n  Precision: ap_fixed<16,6>\n  Strategy: Latency\n")
    line = one_error_line(
        capsys, "convert", "builtin:gru16", "--config", tmp_path / "h.yaml", "-o", tmp_path / "q"
    )
    assert "unknown key 'Strategy'" in line and "docs/config.md" in line


def test_inputs_that_do_not_match_the_network_are_named():
    with pytest.raises(SpillHlsError, match=r"layer 'rnn' reads 2 values per tick, but --inputs gives 1"):
        spill_hls.from_torch(Recurrent(n_in=2), "error")
    assert spill_hls.from_torch(Recurrent(n_in=2), "error,prev_action").prev_action
