"""A user's own network as a controller: a small graph of the layers the IR has, stepped per tick.

`spill-hls import torch` and `spill_hls.from_torch` (convert/torch_import.py) and `spill-hls import
sb3` (convert/sb3_import.py) turn a user's module into this one class, so the model.pt they write
is an ordinary one that every command takes. The graph is a list of layers, each reading the
concatenation of earlier values by name ("input" is the tick's feature vector):

- `linear` (n_in -> n_out, optional bias, fused `relu` or `linear` activation),
- `gru` (one-layer GRU cell, PyTorch gate order; its hidden state is the output),
- `conv1d` (causal, stride 1, dilated, newest output only, fused activation),
- `clamp` (element-wise, `lo`/`hi` or None: ReLU, Hardtanh, clamp), `add` (two equal widths).

The feature vector of a tick is the error e = s - 1, or with `history` N the newest N errors oldest
first (zeros before the spill's first sample), then the previous applied action if `prev_action`.
The last layer's first value is the action in amperes.
"""

from __future__ import annotations

import math
import re
from typing import Any, TypeVar

import torch
from torch import nn

from spill_hls.controllers.base import TorchController, limit_action

_M = TypeVar("_M", bound=nn.Module)
OPS = ("linear", "gru", "conv1d", "clamp", "add")
MAX_LAYERS = 64
MAX_WIDTH = 1024
MAX_HISTORY = 512
#: The longest line buffer of a conv1d layer, samples (as the TCN's receptive field).
MAX_BUFFER = 512
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}\Z")
#: Names the converter gives its own tensors and layers (the error, the feedback, their casts).
RESERVED = ("input", "e", "a_prev", "error_in", "action_in")


class GraphController(TorchController):
    kind = "graph"

    def __init__(
        self,
        layers: list[dict[str, Any]],
        output: str,
        prev_action: bool = False,
        history: int = 1,
        clip: float | None = None,
    ) -> None:
        super().__init__(clip)
        if not isinstance(prev_action, bool):
            raise ValueError(f"prev_action must be true or false, got {prev_action!r}")
        if isinstance(history, bool) or not isinstance(history, int) or not 1 <= history <= MAX_HISTORY:
            raise ValueError(f"history must be an integer in [1, {MAX_HISTORY}], got {history!r}")
        if not isinstance(layers, list) or not 1 <= len(layers) <= MAX_LAYERS:
            raise ValueError(f"a graph has 1 to {MAX_LAYERS} layers")
        self.prev_action, self.history = prev_action, history
        self.specs = [dict(_checked(ly)) for ly in layers]
        self.widths: dict[str, int] = {"input": history + int(prev_action)}
        self.layers = nn.ModuleDict()
        for ly in self.specs:
            self._add(ly)
        if output not in self.widths or output == "input":
            raise ValueError(f"output {output!r} is not a layer of the graph")
        self.output = output

    def _add(self, ly: dict[str, Any]) -> None:
        name, op = ly["name"], ly["op"]
        if name in self.widths:
            raise ValueError(f"layer name {name!r} is used twice (or is 'input')")
        missing = [s for s in ly["inputs"] if s not in self.widths]
        if missing:
            raise ValueError(f"{name}: reads {missing[0]!r}, which no earlier layer writes")
        n = sum(self.widths[s] for s in ly["inputs"])
        if op == "linear":
            _same(name, "n_in", ly["n_in"], n)
            self.layers[name] = nn.Linear(n, _width(ly, "n_out"), bias=_flag(ly, "bias"))
            width = ly["n_out"]
        elif op == "gru":
            _same(name, "n_in", ly["n_in"], n)
            self.layers[name] = nn.GRUCell(n, _width(ly, "hidden"))
            width = ly["hidden"]
        elif op == "conv1d":
            _same(name, "c_in", ly["c_in"], n)
            k, d = _width(ly, "kernel_size"), _width(ly, "dilation")
            if (k - 1) * d + 1 > MAX_BUFFER:
                raise ValueError(f"{name}: receptive field {(k - 1) * d + 1} exceeds {MAX_BUFFER} samples")
            self.layers[name] = nn.Conv1d(n, _width(ly, "c_out"), k, dilation=d)
            width = ly["c_out"]
        elif op == "clamp":
            lo, hi = _bound(ly, "lo"), _bound(ly, "hi")
            if lo is not None and hi is not None and lo > hi:
                raise ValueError(f"{name}: clamp bounds lo {lo:g} > hi {hi:g}")
            width = n
        else:  # add
            if len(ly["inputs"]) != 2 or self.widths[ly["inputs"][0]] != self.widths[ly["inputs"][1]]:
                raise ValueError(f"{name}: add takes two values of one width")
            width = n // 2
        if ly.get("activation", "linear") not in ("linear", "relu") or (
            "activation" in ly and op not in ("linear", "conv1d")
        ):
            raise ValueError(
                f"{name}: activation {ly.get('activation')!r} (linear or relu, on linear and conv1d)"
            )
        if width > MAX_WIDTH:
            raise ValueError(f"{name}: width {width} above {MAX_WIDTH}")
        self.widths[name] = width

    def module(self, name: str, cls: type[_M]) -> _M:
        """The layer's torch module, typed (a ModuleDict's items are plain Modules to a type checker)."""
        mod = self.layers[name]
        if not isinstance(mod, cls):
            raise TypeError(f"{name} is a {type(mod).__name__}, not a {cls.__name__}")
        return mod

    # ----- the tick
    def reset_state(self, batch: int, device: torch.device, dtype: torch.dtype) -> None:
        def zeros(*shape: int) -> torch.Tensor:
            return torch.zeros(*shape, device=device, dtype=dtype)

        self._prev_action = zeros(batch, 1)
        self._window = zeros(batch, self.history)
        self._state: dict[str, torch.Tensor] = {}
        for ly in self.specs:
            if ly["op"] == "gru":
                self._state[ly["name"]] = zeros(batch, ly["hidden"])
            elif ly["op"] == "conv1d":
                length = (ly["kernel_size"] - 1) * ly["dilation"] + 1
                self._state[ly["name"]] = zeros(batch, ly["c_in"], length)

    def take_applied(self, applied: torch.Tensor) -> None:
        """The action actually applied this tick is the next tick's previous-action input."""
        self._prev_action = applied.unsqueeze(-1)

    def features(self, e: torch.Tensor) -> torch.Tensor:
        """This tick's feature vector (B, width of 'input'); shifts the error window."""
        self._window = torch.cat([self._window[:, 1:], e.unsqueeze(-1)], -1)
        return torch.cat([self._window, self._prev_action], -1) if self.prev_action else self._window

    def step_error(self, e: torch.Tensor) -> torch.Tensor:
        self.last_features = self.features(e)  # (kept for the import's check against the user's module)
        values = {"input": self.last_features}
        for ly in self.specs:
            x = torch.cat([values[s] for s in ly["inputs"]], -1)
            values[ly["name"]] = self._layer(ly, x)
        a = values[self.output][:, 0]
        self._prev_action = limit_action(a, self.clip).unsqueeze(-1)
        return a

    def _layer(self, ly: dict[str, Any], x: torch.Tensor) -> torch.Tensor:
        op, name = ly["op"], ly["name"]
        if op == "clamp":
            return torch.clamp(x, ly.get("lo"), ly.get("hi"))
        if op == "add":
            half = x.shape[-1] // 2
            return x[:, :half] + x[:, half:]
        if op == "gru":
            self._state[name] = self.module(name, nn.GRUCell)(x, self._state[name])
            return self._state[name]
        if op == "conv1d":
            conv = self.module(name, nn.Conv1d)
            buf = torch.cat([self._state[name][:, :, 1:], x.unsqueeze(-1)], -1)
            self._state[name] = buf
            y = torch.einsum("bik,oik->bo", buf[:, :, :: ly["dilation"]], conv.weight)
            if conv.bias is not None:
                y = y + conv.bias
        else:
            y = self.module(name, nn.Linear)(x)
        return torch.relu(y) if ly.get("activation") == "relu" else y

    def hyperparameters(self) -> dict[str, Any]:
        out: dict[str, Any] = {"layers": [dict(ly) for ly in self.specs], "output": self.output}
        if self.prev_action:
            out["prev_action"] = True
        if self.history > 1:
            out["history"] = self.history
        return out

    def summary(self) -> str:
        ops = " -> ".join(f"{ly['name']}:{ly['op']}" for ly in self.specs)
        return f"GRAPH({ops}): {self.parameter_count():,} parameters"


_FIELDS = {
    "linear": {"n_in", "n_out", "bias", "activation"},
    "gru": {"n_in", "hidden"},
    "conv1d": {"c_in", "c_out", "kernel_size", "dilation", "activation"},
    "clamp": {"lo", "hi"},
    "add": set(),
}


def _checked(ly: Any) -> dict[str, Any]:
    """A layer's mapping, its keys and their types checked (a model file is untrusted input)."""
    if not isinstance(ly, dict) or ly.get("op") not in OPS:
        op = ly.get("op") if isinstance(ly, dict) else ly
        raise ValueError(f"unknown graph layer {str(op)[:40]!r} (known: {', '.join(OPS)})")
    name = ly.get("name")
    if not isinstance(name, str) or not _NAME.match(name) or name in RESERVED:
        raise ValueError(f"layer name {str(name)[:40]!r} is not an identifier or is reserved")
    inputs = ly.get("inputs")
    if not isinstance(inputs, list) or not inputs or not all(isinstance(s, str) for s in inputs):
        raise ValueError(f"{name}: inputs must be a list of value names")
    extra = set(ly) - {"op", "name", "inputs"} - _FIELDS[ly["op"]]
    if extra:
        raise ValueError(f"{name}: unknown field {sorted(extra)[0]!r} of a {ly['op']} layer")
    return ly


def _width(ly: dict[str, Any], key: str) -> int:
    v = ly.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_WIDTH:
        raise ValueError(f"{ly['name']}: {key} must be an integer in [1, {MAX_WIDTH}], got {v!r}")
    return v


def _same(name: str, key: str, declared: Any, actual: int) -> None:
    if declared != actual:
        raise ValueError(f"{name}: {key} {declared!r} but its inputs hold {actual} values")


def _flag(ly: dict[str, Any], key: str) -> bool:
    v = ly.get(key)
    if not isinstance(v, bool):
        raise ValueError(f"{ly['name']}: {key} must be true or false, got {v!r}")
    return v


def _bound(ly: dict[str, Any], key: str) -> float | None:
    v = ly.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{ly['name']}: {key} must be a finite number or null, got {v!r}")
    return float(v)
