"""Controllers: the paper's parameter counts, PID sign/anti-windup/batched gains, TCN streaming."""

from types import SimpleNamespace

import pytest
import torch
import torch.nn.functional as F

from spill_hls.controllers import GRUController, PIDController, TCNController, limit_action


def fake_spills(batch: int) -> SimpleNamespace:
    return SimpleNamespace(size=batch, device="cpu", dtype=torch.float32)


def run_steps(controller, inputs: torch.Tensor) -> torch.Tensor:
    """Drive a controller open-loop on given intensities (B, T); returns the actions (B, T)."""
    controller.reset(fake_spills(inputs.shape[0]))
    with torch.no_grad():
        return torch.stack([controller.step(inputs[:, t]) for t in range(inputs.shape[1])], 1)


@pytest.mark.parametrize("hidden,paper", [(16, 2.45), (32, 9.51), (64, 37.44), (128, 148.61)])
def test_gru_parameter_count_matches_paper(hidden, paper):
    gru = GRUController(hidden=hidden)
    n = gru.parameter_count()
    assert n == 9 * hidden**2 + 9 * hidden + 1
    assert round(n / 1000, 2) == paper
    assert f"{n:,} parameters" in gru.summary()


def test_gru_feeds_back_the_limited_action():
    torch.manual_seed(0)
    gru = GRUController(hidden=4, clip=0.5)
    with torch.no_grad():
        gru.head.bias.fill_(10.0)  # raw output far beyond the clip
    out = run_steps(gru, torch.ones(3, 5))
    assert torch.all(out.abs() <= 0.5 + 1e-6)
    assert torch.allclose(gru._prev_action, torch.full((3, 1), 0.5))


def test_gru_rejects_bad_hidden():
    with pytest.raises(ValueError):
        GRUController(hidden=0)


def test_pid_negative_feedback_and_clip():
    pid = PIDController(gp=2.0, clip=3.0)
    out = run_steps(pid, torch.tensor([[1.5, 0.5, 10.0]]))
    assert out[0, 0] == pytest.approx(-1.0)  # too much beam lowers the current
    assert out[0, 1] == pytest.approx(1.0)
    assert out[0, 2] == pytest.approx(-3.0)  # clipped


def test_pid_integrator_holds_while_saturated():
    pid = PIDController(gi=1.0, clip=1.0)
    run_steps(pid, torch.full((1, 6), 1.5))  # e = 0.5 per tick; saturates after two ticks
    assert pid._integral.item() == pytest.approx(1.0)


def test_pid_batched_gains_equal_scalar_runs():
    torch.manual_seed(1)
    s = 1 + 0.3 * torch.randn(3, 20)
    gains = torch.tensor([[0.5, 0.1, 0.0], [1.0, 0.0, 0.3], [2.0, 0.2, 0.1]])
    batched = run_steps(PIDController(*gains.T, clip=2.0), s)
    for i, g in enumerate(gains):
        single = run_steps(PIDController(*g.tolist(), clip=2.0), s[i : i + 1])
        assert torch.allclose(batched[i], single[0])


def test_limit_action_bounds():
    a = torch.tensor([-200.0, -4.0, 0.0, 4.0, 200.0])
    assert limit_action(a, None).tolist() == [-80.0, -4.0, 0.0, 4.0, 80.0]
    assert limit_action(a, 3.0).tolist() == [-3.0, -3.0, 0.0, 3.0, 3.0]
    with pytest.raises(ValueError):
        PIDController(clip=0.0)


def test_tcn_streaming_equals_causal_convolution():
    torch.manual_seed(2)
    tcn = TCNController(channels=4)
    assert tcn.receptive_field == 59
    s = 1 + 0.2 * torch.randn(2, 80)
    streamed = run_steps(tcn, s)
    with torch.no_grad():
        x = (s - 1).unsqueeze(1)
        for conv in tcn.convs:
            pad = (tcn.kernel_size - 1) * conv.dilation[0]
            x = torch.relu(F.conv1d(F.pad(x, (pad, 0)), conv.weight, conv.bias, dilation=conv.dilation[0]))
        full = tcn.head(x.transpose(1, 2)).squeeze(-1)
    assert torch.allclose(streamed, full, atol=1e-5)


def test_tcn_rejects_a_receptive_field_beyond_a_spill():
    assert TCNController(dilations=(1, 2, 4, 8, 16, 32, 64, 128)).receptive_field == 511
    with pytest.raises(ValueError, match="receptive field 767 exceeds 512"):
        TCNController(dilations=(1, 2, 4, 8, 16, 32, 64, 128, 128))


def test_tcn_state_does_not_break_module_methods():
    # Regression: the line buffers once shadowed nn.Module._buffers, breaking .to()/state_dict.
    tcn = TCNController(channels=2)
    run_steps(tcn, torch.ones(1, 3))
    tcn.to(torch.float64)
    assert set(tcn.state_dict()) == {k for k, _ in tcn.named_parameters()}
