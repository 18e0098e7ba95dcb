"""model.pt: round trip for every kind, and refusal of corrupt, foreign and code-running files."""

import os
import zipfile
from types import SimpleNamespace

import pytest
import torch

from spill_hls.artifact import load_model, load_model_with_payload, read_artifact, save_model
from spill_hls.controllers import GRUController, PIDController, TCNController
from spill_hls.errors import SpillHlsError


def run_steps(controller, inputs: torch.Tensor) -> torch.Tensor:
    """Drive a controller open-loop on given intensities (B, T); returns the actions (B, T)."""
    controller.reset(SimpleNamespace(size=inputs.shape[0], device="cpu", dtype=torch.float32))
    with torch.no_grad():
        return torch.stack([controller.step(inputs[:, t]) for t in range(inputs.shape[1])], 1)


@pytest.mark.parametrize(
    "make",
    [
        lambda: PIDController(gp=1.5, gi=0.2, gd=0.05, clip=5.0),
        lambda: GRUController(hidden=8, clip=3.0),
        lambda: TCNController(channels=4, dilations=(1, 2, 4)),
    ],
    ids=["pid", "gru", "tcn"],
)
def test_round_trip_every_kind(tmp_path, make):
    torch.manual_seed(0)
    ctrl = make()
    path = save_model(tmp_path / "m.pt", ctrl, {"training_seeds": [0, 1], "loss": "sl"})
    back, payload = load_model_with_payload(path)
    assert type(back) is type(ctrl) and back.clip == ctrl.clip
    assert back.hyperparameters() == ctrl.hyperparameters()
    assert payload["provenance"]["training_seeds"] == [0, 1]
    assert "date" in payload["provenance"] and "spill_hls_version" in payload["provenance"]
    s = 1 + 0.3 * torch.randn(2, 30)
    assert torch.allclose(run_steps(back, s), run_steps(ctrl, s))


def test_refuses_to_overwrite_without_force(tmp_path):
    path = save_model(tmp_path / "m.pt", PIDController(gp=1.0))
    with pytest.raises(SpillHlsError, match="--force"):
        save_model(path, PIDController(gp=2.0))
    save_model(path, PIDController(gp=2.0), force=True)
    assert load_model(path).gains()[0] == 2.0


def test_batched_pid_cannot_be_saved(tmp_path):
    with pytest.raises(ValueError):
        save_model(tmp_path / "m.pt", PIDController(gp=torch.ones(3)))


def refused(path, match):
    with pytest.raises(SpillHlsError, match=match) as info:
        read_artifact(path)
    assert "\n" not in str(info.value)


def test_refuses_corrupt_and_truncated(tmp_path):
    good = save_model(tmp_path / "m.pt", GRUController(hidden=4)).read_bytes()
    (tmp_path / "trunc.pt").write_bytes(good[: len(good) // 2])
    refused(tmp_path / "trunc.pt", "not a model file")
    flipped = bytearray(good)
    for i in range(60, 400):
        flipped[i] ^= 0xFF
    (tmp_path / "flip.pt").write_bytes(bytes(flipped))
    refused(tmp_path / "flip.pt", "not a readable model file|not a model file")
    refused(tmp_path / "missing.pt", "not found")


def test_refuses_foreign_files(tmp_path):
    (tmp_path / "text.pt").write_text("hello")
    refused(tmp_path / "text.pt", "not a model file")
    with zipfile.ZipFile(tmp_path / "other.zip", "w") as z:
        z.writestr("hello.txt", "hi")
    refused(tmp_path / "other.zip", "not a readable model file")
    torch.save({"weights": torch.zeros(3)}, tmp_path / "plain.pt")
    refused(tmp_path / "plain.pt", "not a spill-hls model")


class _RunsCode:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.mkdir, (self.marker,))


def test_refuses_pickle_that_would_run_code(tmp_path):
    marker = tmp_path / "pwned"
    payload = {
        "format": "spill-hls-model",
        "format_version": 1,
        "kind": "pid",
        "evil": _RunsCode(str(marker)),
    }
    torch.save(payload, tmp_path / "evil.pt")
    refused(tmp_path / "evil.pt", "would run code")
    assert not marker.exists()


def test_refuses_mismatched_architecture(tmp_path):
    path = save_model(tmp_path / "m.pt", GRUController(hidden=4))
    payload = torch.load(path, weights_only=True)
    payload["hyperparameters"] = {"hidden": 8}
    torch.save(payload, tmp_path / "bad.pt")
    with pytest.raises(SpillHlsError, match="architecture"):
        load_model(tmp_path / "bad.pt")
    payload["kind"] = "lstm"
    torch.save(payload, tmp_path / "kind.pt")
    refused(tmp_path / "kind.pt", "unknown controller kind")


def test_unknown_builtin():
    with pytest.raises(SpillHlsError, match="no built-in model"):
        read_artifact("builtin:no-such-model")
