"""A Stable-Baselines3 policy (PPO or A2C `MlpPolicy`, trained on Spill-v0) -> GraphController.

The policy's deterministic action is its actor's mean, clipped to the action space: dense layers
on the env's observation, the newest `history` intensity samples oldest first (1 before the
spill's first sample). That window is the controller's error window (s = e + 1, the 1 folded into
the first layer's bias; the env's padding 1 is the window's zeros after a reset), and the clip is
the action space's bound. Only the zip's JSON description and `policy.pth` are read, the latter
with torch.load(weights_only=True): nothing of the file is unpickled, so no code in it runs, and
stable-baselines3 itself is not needed to import (only to train).
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from pathlib import Path
from typing import Any

import torch

from spill_hls.controllers.graph import GraphController
from spill_hls.errors import SpillHlsError

#: What SB3 records for the activation of a policy built with policy_kwargs activation_fn=nn.ReLU.
_RELU = "torch.nn.modules.activation.ReLU"


def _member(z: zipfile.ZipFile, name: str, path: str | Path) -> bytes:
    if name not in z.namelist():
        raise SpillHlsError(
            f"{path}: no '{name}' in the zip; not a Stable-Baselines3 model (model.save writes one)"
        )
    return z.read(name)


def read_policy(path: str | Path) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    """(the zip's `data` JSON, the policy's state dict) of an SB3 model file."""
    if not Path(path).is_file():
        raise SpillHlsError(f"policy file not found: {path}")
    if not zipfile.is_zipfile(path):
        raise SpillHlsError(f"{path}: not a Stable-Baselines3 model (a zip written by model.save)")
    with zipfile.ZipFile(path) as z:
        try:
            data = json.loads(_member(z, "data", path))
        except json.JSONDecodeError:
            raise SpillHlsError(f"{path}: its 'data' member is not JSON") from None
        _member(z, "policy.pth", path)
        with z.open("policy.pth") as f:
            try:
                state = torch.load(io.BytesIO(f.read()), map_location="cpu", weights_only=True)
            except Exception:  # noqa: BLE001 - any failure to parse a user's file is the user's error
                raise SpillHlsError(f"{path}: policy.pth is not a readable state dict") from None
    if not isinstance(data, dict) or not isinstance(state, dict):
        raise SpillHlsError(f"{path}: not a Stable-Baselines3 model")
    return data, state


def _numbers(text: Any) -> list[float]:
    """The numbers of numpy's repr of a small array ('[-80.]', '[4]')."""
    return [float(x) for x in re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?inf", str(text))]


def import_sb3(path: str | Path) -> tuple[GraphController, str, dict[str, Any]]:
    """(controller, what the file was, provenance) of an SB3 PPO/A2C MlpPolicy on Spill-v0."""
    data, state = read_policy(path)
    module = str(data.get("policy_class", {}).get("__module__", ""))
    if module.startswith(("stable_baselines3.sac", "stable_baselines3.td3", "stable_baselines3.ddpg")):
        raise SpillHlsError(
            f"{path}: a {module.split('.')[1].upper()} actor ends in tanh, which the IR has only inside "
            "a GRU; PPO and A2C MlpPolicy (activation_fn=nn.ReLU) are supported"
        )
    if module != "stable_baselines3.common.policies" or "action_net.weight" not in state:
        raise SpillHlsError(f"{path}: not a PPO/A2C actor-critic policy ({module or 'no policy class'})")
    kwargs = data.get("policy_kwargs", {})
    activation = str(kwargs.get("activation_fn", "<class 'torch.nn.modules.activation.Tanh'> (the default)"))
    if _RELU not in activation:
        raise SpillHlsError(
            f"{path}: the policy's activation is {activation}; the IR has tanh only inside a GRU: train with "
            "policy_kwargs=dict(activation_fn=torch.nn.ReLU)"
        )
    if kwargs.get("squash_output") or any(k.startswith("features_extractor.") for k in state):
        raise SpillHlsError(
            f"{path}: a squashed output or a features extractor with weights is not supported"
        )
    obs, act = data.get("observation_space", {}), data.get("action_space", {})
    shape, low, high = _numbers(obs.get("_shape")), _numbers(act.get("low")), _numbers(act.get("high"))
    if len(shape) != 1 or len(low) != 1 or len(high) != 1 or low[0] != -high[0] or not high[0] > 0:
        raise SpillHlsError(
            f"{path}: observation {obs.get('_shape')}, action [{act.get('low')}, {act.get('high')}]: not "
            "Spill-v0's (a window of samples, one symmetric action in A)"
        )
    history = int(shape[0])
    idx = sorted(
        {int(m.group(1)) for k in state if (m := re.match(r"mlp_extractor\.policy_net\.(\d+)\.weight$", k))}
    )
    names = [f"mlp_extractor.policy_net.{i}" for i in idx] + ["action_net"]
    specs, params, src = [], {}, "input"
    for j, key in enumerate(names):
        w = state[f"{key}.weight"].double()
        b = state.get(f"{key}.bias")
        b = torch.zeros(w.shape[0], dtype=torch.float64) if b is None else b.double()
        if j == 0:  # the observation is s = e + 1: fold the 1 into the bias
            b = b + w.sum(1)
        name = "action_net" if key == "action_net" else f"policy_net_{idx[j]}"
        last = key == "action_net"
        specs.append(
            {
                "op": "linear",
                "name": name,
                "inputs": [src],
                "n_in": int(w.shape[1]),
                "n_out": int(w.shape[0]),
                "bias": True,
                "activation": "linear" if last else "relu",
            }
        )
        params[name] = (w, b)
        src = name
    try:
        c = GraphController(specs, "action_net", history=history, clip=min(high[0], 80.0))
        with torch.no_grad():
            for name, (w, b) in params.items():
                lin = c.module(name, torch.nn.Linear)
                lin.weight.copy_(w)
                lin.bias.copy_(b)
    except (ValueError, RuntimeError) as exc:
        raise SpillHlsError(f"{path}: the policy does not fit: {exc}") from None
    algo = "PPO/A2C"
    info = {"sb3_policy": "MlpPolicy", "history": history, "action_bound": high[0]}
    return c.eval(), f"Stable-Baselines3 {algo} MlpPolicy, observation window {history}", info
