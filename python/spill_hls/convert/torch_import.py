"""A user's PyTorch module -> GraphController: the layers read off its torch.fx graph, then checked.

`from_torch(module, inputs="error,prev_action")` traces the module with torch.fx (a
`torch.export` program's graph is read the same way, at the ATen level), maps each node onto a
layer the IR has (see controllers/graph.py) and refuses, naming it, any layer or pattern it lacks.
The module's tensors are laid out as PyTorch's own layers want them: (batch, time, features) for
Linear and `nn.GRU(batch_first=True)`, (time, batch, features) for a GRU without it, (batch,
channels, time) for Conv1d, or (batch, features) per tick; the layout is found by trying them.
A Conv1d must be causal: its input padded on the left by (k-1)·d (`F.pad(x, (p, 0))`), or
`padding=p` with the last p outputs dropped (`y[..., :-p]`). Last, the converted controller is
stepped tick by tick beside the module on random errors, and the import is refused unless the two
agree (so a pattern read wrongly can never pass silently).
"""

from __future__ import annotations

import copy
import operator
import warnings
from dataclasses import dataclass, field, replace
from typing import Any

import torch
import torch.nn.functional as F
from torch import fx, nn

from spill_hls.controllers.graph import RESERVED, GraphController
from spill_hls.errors import SpillHlsError

SUPPORTED = (
    "nn.Linear, one-layer nn.GRU, causal nn.Conv1d (stride 1, dilation any), ReLU, ReLU6, Hardtanh, "
    "clamp, residual add, cat, transpose, the newest step ([:, -1]), Identity, Dropout"
)
#: The largest difference allowed between the module and the imported graph, A (float64 both; a
#: graph exported in float32 is run in float32, within about 1e-6 of float64).
CHECK_TOLERANCE = 1e-5
LAYOUTS = ("btf", "bft", "tbf", "bf")  # (batch, time, features), (batch, features, time), ...
_TIME = {"btf": 1, "bft": 2, "tbf": 0, "bf": None}
_FEAT = {"btf": 2, "bft": 1, "tbf": 2, "bf": 1}


class _LayoutError(Exception):
    """The graph does not fit the tried input layout (another may fit)."""


def _refuse(what: str) -> SpillHlsError:
    return SpillHlsError(f"{what}; supported: {SUPPORTED}")


@dataclass
class Inputs:
    """What the network reads per tick: the error (a window of `history` errors) and the previous action."""

    prev_action: bool = False
    history: int = 1

    @property
    def width(self) -> int:
        return self.history + int(self.prev_action)


def parse_inputs(spec: str | Inputs) -> Inputs:
    """`error[,prev_action][,history=N]` -> Inputs; one line for anything else."""
    if isinstance(spec, Inputs):
        return spec
    out, seen = Inputs(), set()
    for raw in str(spec).split(","):
        tok = raw.strip()
        key = tok.split("=", 1)[0]
        if key in seen:
            raise SpillHlsError(f"--inputs names {key!r} twice")
        seen.add(key)
        if tok == "error":
            continue
        if tok == "prev_action":
            out.prev_action = True
        elif key == "history" and tok[len("history=") :].isdigit():
            out.history = int(tok[len("history=") :])
        else:
            raise SpillHlsError(f"--inputs: unknown input {tok!r} (error[,prev_action][,history=N])")
    if "error" not in seen:
        raise SpillHlsError("--inputs must name error (the network reads the error e = s - 1)")
    if not 1 <= out.history <= 512:
        raise SpillHlsError(f"--inputs: history must be in [1, 512], got {out.history}")
    return out


@dataclass
class _V:
    """A value of the graph: the graph sources it concatenates, its width and its layout."""

    kind: str  # "stream", "gru" (nn.GRU's tuple), "hn" (its final state), "zeros" (an initial state)
    parts: list[str] = field(default_factory=list)
    width: int = 0
    layout: str = "btf"
    pad: int = 0  # left zero padding on the time axis, pending (for the next conv)
    chomp: int = 0  # outputs on the right to drop (after a padded conv)


class _Walk:
    """One pass over an fx graph with the input in one layout, collecting graph layers."""

    def __init__(self, gm: fx.GraphModule, inputs: Inputs, layout: str) -> None:
        self.gm, self.inputs, self.layout = gm, inputs, layout
        self.specs: list[dict[str, Any]] = []
        self.params: dict[str, dict[str, torch.Tensor]] = {}
        self.vals: dict[fx.Node, Any] = {}
        self.made_by: dict[str, fx.Node] = {}  # layer -> the node whose value it is (for relu fusion)
        self.output: _V | None = None

    # ----- names and values
    def name(self, base: str) -> str:
        n = "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in base).strip("_") or "layer"
        if not (n[0].isalpha() or n[0] == "_"):
            n = f"l_{n}"
        n, i = n[:60], 1
        taken = {s["name"] for s in self.specs} | set(RESERVED)
        out = n
        while out in taken:
            i += 1
            out = f"{n}_{i}"
        return out

    def stream(self, node: Any, what: str) -> _V:
        v = self.vals.get(node) if isinstance(node, fx.Node) else None
        if not isinstance(v, _V) or v.kind != "stream":
            raise _refuse(f"{what}: reads {node!r}, which is not a tensor of the network's signal")
        return v

    def add(
        self, node: fx.Node, spec: dict[str, Any], v: _V, params: dict[str, torch.Tensor] | None = None
    ) -> _V:
        self.specs.append(spec)
        if params:
            self.params[spec["name"]] = params
        self.made_by[spec["name"]] = node
        width = spec.get("n_out") or spec.get("hidden") or spec.get("c_out") or v.width
        return _V("stream", [spec["name"]], int(width), v.layout)

    # ----- the walk
    def run(self) -> None:
        placeholders = [n for n in self.gm.graph.nodes if n.op == "placeholder"]
        if len(placeholders) != 1:
            raise SpillHlsError(
                f"the module's forward takes {len(placeholders)} tensors; it must take one (the "
                "per-tick inputs, concatenated)"
            )
        for node in self.gm.graph.nodes:
            if node.op == "placeholder":
                self.vals[node] = _V("stream", ["input"], self.inputs.width, self.layout)
            elif node.op == "get_attr":
                self.vals[node] = _attr(self.gm, str(node.target))
            elif node.op == "output":
                out = node.args[0]
                while isinstance(out, (tuple, list)) and len(out) == 1:
                    out = out[0]
                self.output = self.stream(out, "the module's output")
            elif node.op == "call_module" and str(node.target).startswith("_guards"):
                continue
            elif not node.users:
                continue  # a value nothing reads (nn.GRU's h_n in an exported graph)
            else:
                self.vals[node] = self.node(node)

    def node(self, node: fx.Node) -> Any:
        if node.op == "call_module":
            mod = self.gm.get_submodule(str(node.target))
            return self.module(node, mod, str(node.target))
        fn = node.target
        label = node.name
        args = list(node.args)
        kw = dict(node.kwargs)
        key = _canonical(fn) if node.op == "call_function" else f"method:{fn}"
        return self.function(node, key, args, kw, label)

    def module(self, node: fx.Node, mod: nn.Module, target: str) -> Any:
        x = node.args[0] if node.args else None
        label = self.name(target)
        if isinstance(mod, (nn.Identity, nn.Dropout)):
            return self.stream(x, target)
        if isinstance(mod, nn.Linear):
            return self.linear(node, x, mod.weight, mod.bias, label)
        if isinstance(mod, nn.GRU):
            if len(node.args) > 1 and node.args[1] is not None:
                raise _refuse(f"layer {target!r} (GRU) is given an initial state; it must start from zeros")
            return self.gru(node, x, mod, label)
        if isinstance(mod, nn.Conv1d):
            if mod.padding_mode != "zeros" or isinstance(mod.padding, str):
                raise _refuse(
                    f"layer {target!r} (Conv1d) pads {mod.padding!r} ({mod.padding_mode}); give a number"
                )
            return self.conv(
                node,
                x,
                mod.weight,
                mod.bias,
                mod.stride[0],
                mod.padding[0],
                mod.dilation[0],
                mod.groups,
                label,
            )
        if isinstance(mod, nn.ReLU):
            return self.relu(node, x, label)
        if isinstance(mod, nn.ReLU6):
            return self.clamp(node, x, 0.0, 6.0, label)
        if isinstance(mod, nn.Hardtanh):
            return self.clamp(node, x, float(mod.min_val), float(mod.max_val), label)
        if isinstance(mod, (nn.ConstantPad1d, nn.ZeroPad1d)):
            value = float(getattr(mod, "value", 0.0))
            return self.pad(x, list(mod.padding), value, target)
        kind = type(mod).__name__
        hint = " (the IR has tanh and sigmoid only inside a GRU)" if kind in ("Tanh", "Sigmoid") else ""
        raise _refuse(f"layer {target!r} ({kind}) is not supported{hint}")

    def function(self, node: fx.Node, key: str, args: list[Any], kw: dict[str, Any], label: str) -> Any:
        if key in ("identity", "method:contiguous", "method:clone", "method:detach"):
            return self.stream(args[0], label)
        if key == "dropout":
            if (len(args) > 2 and args[2]) or kw.get("train") or kw.get("training"):
                raise _refuse(f"{label}: dropout in training mode")
            return self.stream(args[0], label)
        if key in ("relu", "method:relu"):
            return self.relu(node, args[0], self.name(label))
        if key in ("clamp", "method:clamp", "method:clip"):
            lo = args[1] if len(args) > 1 else kw.get("min")
            hi = args[2] if len(args) > 2 else kw.get("max")
            if not all(b is None or isinstance(b, (int, float)) for b in (lo, hi)):
                raise _refuse(f"{label}: clamp to tensor bounds")
            return self.clamp(node, args[0], lo, hi, self.name(label))
        if key == "hardtanh":
            lo = args[1] if len(args) > 1 else kw.get("min_val", -1.0)
            hi = args[2] if len(args) > 2 else kw.get("max_val", 1.0)
            return self.clamp(node, args[0], float(lo), float(hi), self.name(label))
        if key in ("add", "method:add"):
            if kw.get("alpha", 1) != 1 or len(args) > 2:
                raise _refuse(f"{label}: add with a scale")
            return self.add_values(node, args[0], args[1], self.name(label))
        if key == "linear":
            w, b = args[1], args[2] if len(args) > 2 else kw.get("bias")
            return self.linear(
                node,
                args[0],
                _tensor(w, label),
                None if b is None else _tensor(b, label),
                self.name(_owner(w, label)),
            )
        if key == "conv1d":
            w = args[1]
            b = args[2] if len(args) > 2 else None
            stride, padding, dilation, groups = (
                _one(args[i]) if len(args) > i else d for i, d in ((3, 1), (4, 0), (5, 1), (6, 1))
            )
            if isinstance(padding, str):
                raise _refuse(f"{label}: Conv1d padding {padding!r}; give it as a number")
            return self.conv(
                node,
                args[0],
                _tensor(w, label),
                None if b is None else _tensor(b, label),
                stride,
                padding,
                dilation,
                groups,
                self.name(_owner(w, label)),
            )
        if key == "gru":
            return self.aten_gru(node, args, label)
        if key == "zeros":
            return _V("zeros")
        if key in ("aten:sym_size", "method:size"):  # a shape (of a GRU's initial zeros)
            return _V("int")
        if key == "getitem":
            return self.getitem(args[0], args[1], label)
        if key == "select":
            v = self.stream(args[0], label)
            return self.index(v, int(args[1]), int(args[2]), label)
        if key == "slice":
            v = self.stream(args[0], label)
            dim = int(args[1]) if len(args) > 1 else 0
            start = args[2] if len(args) > 2 else None
            end = args[3] if len(args) > 3 else None
            step = args[4] if len(args) > 4 else 1
            return self.slice(v, dim, start, end, step, label)
        if key in ("transpose", "method:transpose"):
            return self.transpose(args[0], int(args[1]), int(args[2]), label)
        if key in ("permute", "method:permute"):
            dims = args[1] if len(args) == 2 and isinstance(args[1], (list, tuple)) else args[1:]
            return self.permute(args[0], [int(d) for d in dims], label)
        if key in ("squeeze", "method:squeeze", "method:flatten", "flatten"):
            v = self.stream(args[0], label)
            if v.width != 1:
                raise _refuse(f"{label}: squeeze/flatten of {v.width} features (only the width-1 action)")
            return v
        if key == "cat":
            return self.cat(args[0], int(args[1]) if len(args) > 1 else int(kw.get("dim", 0)), label)
        if key == "pad":
            mode = args[2] if len(args) > 2 else kw.get("mode", "constant")
            value = args[3] if len(args) > 3 else kw.get("value", 0.0)
            if mode != "constant":
                raise _refuse(f"{label}: {mode} padding")
            return self.pad(args[0], list(args[1]), float(value or 0.0), label)
        shown = key.split(":", 1)[-1]
        hint = (
            " (the IR has tanh and sigmoid only inside a GRU)"
            if "tanh" in shown or "sigmoid" in shown
            else ""
        )
        raise _refuse(f"operation {label!r} ({shown}) is not supported{hint}")

    # ----- layers
    def mismatch(self, name: str, n_in: int, v: _V) -> Exception:
        """A layer whose input width is not its value's: on the network's input, --inputs is wrong."""
        if v.parts == ["input"]:
            i = self.inputs
            given = ("the newest error" if i.history == 1 else f"{i.history} errors") + (
                " and the previous action" if i.prev_action else ""
            )
            return SpillHlsError(
                f"layer {name!r} reads {n_in} values per tick, but --inputs gives {v.width} ({given}): "
                "declare what the network reads with error[,prev_action][,history=N]"
            )
        return _LayoutError(f"{name}: {n_in} inputs, the value holds {v.width}")

    def _feat(self, v: _V, what: str) -> None:
        if v.layout == "bft" or v.pad or v.chomp:
            raise _LayoutError(f"{what} on a (batch, channels, time) tensor")

    def linear(self, node: fx.Node, x: Any, w: torch.Tensor, b: torch.Tensor | None, name: str) -> _V:
        v = self.stream(x, name)
        self._feat(v, name)
        n_out, n_in = w.shape
        if n_in != v.width:
            raise self.mismatch(name, n_in, v)
        spec = {
            "op": "linear",
            "name": name,
            "inputs": v.parts,
            "n_in": n_in,
            "n_out": n_out,
            "bias": b is not None,
            "activation": "linear",
        }
        return self.add(node, spec, v, {"weight": w, **({"bias": b} if b is not None else {})})

    def gru(self, node: fx.Node, x: Any, mod: nn.GRU, name: str) -> _V:
        if mod.num_layers != 1 or mod.bidirectional:
            extra = ", bidirectional" if mod.bidirectional else ""
            raise _refuse(
                f"layer {name!r} (GRU) has {mod.num_layers} layers{extra}; one layer, one direction is"
            )
        p = {k: getattr(mod, f"{k}_l0") for k in ("weight_ih", "weight_hh")}
        h = mod.hidden_size
        for k in ("bias_ih", "bias_hh"):
            p[k] = getattr(mod, f"{k}_l0") if mod.bias else torch.zeros(3 * h)
        return self._gru(node, x, p, bool(mod.batch_first), name)

    def aten_gru(self, node: fx.Node, args: list[Any], label: str) -> _V:
        x, hx, params, has_bias, layers, _drop, _train, bidir, batch_first = args[:9]
        if not (isinstance(self.vals.get(hx), _V) and self.vals[hx].kind == "zeros"):
            raise _refuse(f"{label}: the GRU is given an initial state; it must start from zeros")
        if int(layers) != 1 or bidir:
            raise _refuse(
                f"{label}: a GRU of {layers} layers{', bidirectional' if bidir else ''}; one layer is"
            )
        ts = [_tensor(t, label) for t in params]
        h = ts[1].shape[1]
        p = dict(zip(("weight_ih", "weight_hh"), ts[:2], strict=True))
        p.update(zip(("bias_ih", "bias_hh"), ts[2:4] if has_bias else [torch.zeros(3 * h)] * 2, strict=True))
        return self._gru(node, x, p, bool(batch_first), self.name(_owner(params[0], label)))

    def _gru(self, node: fx.Node, x: Any, p: dict[str, torch.Tensor], batch_first: bool, name: str) -> _V:
        v = self.stream(x, name)
        if v.layout != ("btf" if batch_first else "tbf") or v.pad or v.chomp:
            raise _LayoutError(f"{name}: a GRU on a {v.layout} tensor")
        h = p["weight_hh"].shape[1]
        if p["weight_ih"].shape[1] != v.width:
            raise self.mismatch(name, int(p["weight_ih"].shape[1]), v)
        spec = {"op": "gru", "name": name, "inputs": v.parts, "n_in": v.width, "hidden": h}
        out = self.add(node, spec, v, p)
        return replace(out, kind="gru")

    def conv(
        self,
        node: fx.Node,
        x: Any,
        w: torch.Tensor,
        b: torch.Tensor | None,
        stride: int,
        padding: int,
        dilation: int,
        groups: int,
        name: str,
    ) -> _V:
        v = self.stream(x, name)
        if v.layout != "bft" or v.chomp:
            raise _LayoutError(f"{name}: Conv1d on a {v.layout} tensor")
        c_out, c_in, k = w.shape
        if stride != 1 or groups != 1:
            raise _refuse(
                f"layer {name!r} (Conv1d) has stride {stride}, groups {groups}; stride 1, groups 1 is"
            )
        if c_in != v.width:
            raise self.mismatch(name, c_in, v)
        need = (k - 1) * dilation
        if (padding, v.pad) not in ((need, 0), (0, need)) and need:
            raise _refuse(
                f"layer {name!r} (Conv1d) is not causal: pad its input on the left by (k-1)*d = {need} "
                f"(F.pad(x, ({need}, 0))), or give padding={need} and drop the last {need} outputs"
            )
        spec = {
            "op": "conv1d",
            "name": name,
            "inputs": v.parts,
            "c_in": c_in,
            "c_out": c_out,
            "kernel_size": k,
            "dilation": dilation,
            "activation": "linear",
        }
        bias = torch.zeros(c_out) if b is None else b
        out = self.add(node, spec, v, {"weight": w, "bias": bias})
        return replace(out, layout="bft", chomp=padding if need else 0)

    def relu(self, node: fx.Node, x: Any, name: str) -> _V:
        v = self.stream(x, name)
        if len(v.parts) == 1 and not v.pad:  # (a pending chomp commutes with an element-wise relu)
            spec = next((s for s in self.specs if s["name"] == v.parts[0]), None)
            src = self.made_by.get(v.parts[0])
            if (
                spec
                and spec["op"] in ("linear", "conv1d")
                and spec["activation"] == "linear"
                and src is not None
                and len(src.users) == 1
                and self.vals.get(src) is not None
                and self.vals[src].parts == v.parts
            ):
                spec["activation"] = "relu"
                return v
        return self.clamp(node, x, 0.0, None, name)

    def clamp(self, node: fx.Node, x: Any, lo: float | None, hi: float | None, name: str) -> _V:
        v = self.stream(x, name)
        if v.pad or v.chomp or len(v.parts) != 1:
            raise _refuse(f"{name}: clamp of a concatenation or a padded value")
        spec = {
            "op": "clamp",
            "name": name,
            "inputs": v.parts,
            "lo": None if lo is None else float(lo),
            "hi": None if hi is None else float(hi),
        }
        return replace(self.add(node, spec, v), layout=v.layout)

    def add_values(self, node: fx.Node, a: Any, b: Any, name: str) -> _V:
        if not isinstance(a, fx.Node) or not isinstance(b, fx.Node):
            raise _refuse(f"{name}: add of a constant")
        va, vb = self.stream(a, name), self.stream(b, name)
        if va.layout != vb.layout or va.width != vb.width:
            raise _LayoutError(f"{name}: add of {va.layout}[{va.width}] and {vb.layout}[{vb.width}]")
        if va.pad or vb.pad or va.chomp or vb.chomp or len(va.parts) != 1 or len(vb.parts) != 1:
            raise _refuse(f"{name}: add of a concatenation or a padded value")
        spec = {"op": "add", "name": name, "inputs": va.parts + vb.parts}
        return replace(self.add(node, spec, va), width=va.width)

    # ----- shapes
    def getitem(self, x: Any, idx: Any, label: str) -> _V:
        v = self.vals.get(x)
        if isinstance(v, _V) and v.kind == "gru":
            if idx == 0:
                return replace(v, kind="stream")
            if idx == 1:
                return replace(v, kind="hn")
        if isinstance(v, _V) and v.kind == "hn":
            if idx in (0, -1):
                return replace(v, kind="stream", layout="bf")
            raise _refuse(f"{label}: h_n[{idx!r}]")
        v = self.stream(x, label)
        idx = idx if isinstance(idx, tuple) else (idx,)
        if Ellipsis in idx:
            at = idx.index(Ellipsis)
            idx = idx[:at] + (slice(None),) * (3 - len(idx) + 1) + idx[at + 1 :]
        full = [i for i, t in enumerate(idx) if t == slice(None)]
        rest = [i for i in range(len(idx)) if i not in full]
        if len(rest) != 1:
            raise _refuse(f"{label}: indexing {idx!r}")
        dim = rest[0]
        t = idx[dim]
        if isinstance(t, int):
            return self.index(v, dim, t, label)
        if isinstance(t, slice):
            return self.slice(v, dim, t.start, t.stop, t.step or 1, label)
        raise _refuse(f"{label}: indexing {idx!r}")

    def index(self, v: _V, dim: int, i: int, label: str) -> _V:
        time = _TIME[v.layout]
        if time is None or dim % 3 != time or i != -1 or v.pad or v.chomp:
            raise _LayoutError(
                f"{label}: index {i} on axis {dim} of a {v.layout} tensor (only the newest step, -1)"
            )
        return replace(v, layout="bf")

    def slice(self, v: _V, dim: int, start: Any, end: Any, step: Any, label: str) -> _V:
        time = _TIME[v.layout]
        if step == 1 and start in (None, 0) and (end is None or (isinstance(end, int) and end >= 2**62)):
            return v  # the whole axis
        if (
            time is not None
            and dim % 3 == time
            and step == 1
            and start in (None, 0)
            and v.chomp
            and end == -v.chomp
        ):
            return replace(v, chomp=0)
        raise _refuse(
            f"{label}: slicing axis {dim} [{start}:{end}:{step}] (only [..., :-p] after a padded Conv1d)"
        )

    def transpose(self, x: Any, d0: int, d1: int, label: str) -> _V:
        v = self.stream(x, label)
        if v.layout == "bf":
            raise _LayoutError(f"{label}: transpose of a (batch, features) tensor")
        pair = {d0 % 3, d1 % 3}
        swaps = {("btf", 1): "bft", ("bft", 1): "btf", ("tbf", 0): "btf", ("btf", 0): "tbf"}
        key = (v.layout, 1 if pair == {1, 2} else 0 if pair == {0, 1} else -1)
        if key not in swaps or v.chomp:
            raise _LayoutError(f"{label}: transpose {d0}, {d1} of a {v.layout} tensor")
        return replace(v, layout=swaps[key], pad=0 if not v.pad else _no_pad(label))

    def permute(self, x: Any, dims: list[int], label: str) -> _V:
        d = [i % 3 for i in dims]
        if d == [0, 2, 1]:
            return self.transpose(x, 1, 2, label)
        if d == [1, 0, 2]:
            return self.transpose(x, 0, 1, label)
        if d == [0, 1, 2]:
            return self.stream(x, label)
        raise _LayoutError(f"{label}: permute {dims}")

    def cat(self, xs: Any, dim: int, label: str) -> _V:
        vs = [self.stream(x, label) for x in xs]
        lay = vs[0].layout
        if (
            any(v.layout != lay or v.pad or v.chomp for v in vs)
            or dim % (2 if lay == "bf" else 3) != _FEAT[lay]
        ):
            raise _LayoutError(f"{label}: cat on axis {dim} of {lay} tensors")
        return _V("stream", [p for v in vs for p in v.parts], sum(v.width for v in vs), lay)

    def pad(self, x: Any, amounts: list[int], value: float, label: str) -> _V:
        v = self.stream(x, label)
        if value != 0.0:
            raise _refuse(f"{label}: padding with {value:g} (zeros only)")
        if all(a == 0 for a in amounts):
            return v
        if v.layout != "bft" or len(amounts) != 2 or amounts[1] != 0 or v.chomp:
            raise _LayoutError(
                f"{label}: padding {amounts} of a {v.layout} tensor (left padding of the time axis only)"
            )
        return replace(v, pad=v.pad + int(amounts[0]))


def _no_pad(label: str) -> int:
    raise _refuse(f"{label}: a transpose between a padding and its Conv1d")


def _one(v: Any) -> Any:
    return v[0] if isinstance(v, (list, tuple)) else v


def _attr(gm: nn.Module, target: str) -> Any:
    obj: Any = gm
    for part in target.split("."):
        obj = getattr(obj, part)
    return obj


def _tensor(node: Any, label: str) -> torch.Tensor:
    owner = node.graph.owning_module if isinstance(node, fx.Node) and node.op == "get_attr" else None
    value = _attr(owner, str(node.target)) if owner is not None else None
    if not isinstance(value, torch.Tensor):
        raise _refuse(f"{label}: a weight computed inside the graph")
    return value


def _owner(node: Any, label: str) -> str:
    """The layer's own name: its weight's owner ('head' of head.weight), else the node's."""
    if isinstance(node, fx.Node) and node.op == "get_attr" and "." in str(node.target):
        return str(node.target).rsplit(".", 1)[0]
    return label


def _canonical(fn: Any) -> str:
    """One name for a function node, whether torch-level (torch.relu) or ATen-level (aten.relu.default)."""
    direct = {
        operator.getitem: "getitem",
        operator.add: "add",
        torch.add: "add",
        torch.relu: "relu",
        F.relu: "relu",
        torch.clamp: "clamp",
        torch.clip: "clamp",
        F.hardtanh: "hardtanh",
        F.pad: "pad",
        torch.cat: "cat",
        torch.concat: "cat",
        torch.transpose: "transpose",
        torch.permute: "permute",
        torch.squeeze: "squeeze",
        torch.flatten: "flatten",
        F.dropout: "dropout",
        F.linear: "linear",
        F.conv1d: "conv1d",
    }
    if fn in direct:
        return direct[fn]
    name = getattr(fn, "__name__", str(fn))
    packet = getattr(fn, "_overloadpacket", None)
    if packet is not None:  # an ATen overload: aten.relu.default -> relu
        base = str(getattr(packet, "__name__", name)).split(".")[-1]
        aten = {
            "relu": "relu",
            "clamp": "clamp",
            "clip": "clamp",
            "hardtanh": "hardtanh",
            "add": "add",
            "linear": "linear",
            "conv1d": "conv1d",
            "gru": "gru",
            "zeros": "zeros",
            "select": "select",
            "slice": "slice",
            "transpose": "transpose",
            "permute": "permute",
            "squeeze": "squeeze",
            "cat": "cat",
            "pad": "pad",
            "constant_pad_nd": "pad",
            "dropout": "dropout",
            "clone": "identity",
            "contiguous": "identity",
            "alias": "identity",
            "detach": "identity",
            "flatten": "flatten",
        }
        if base in aten:
            return aten[base]
        return f"aten:{base}"
    return name


def _traced(module: nn.Module) -> fx.GraphModule:
    if isinstance(module, fx.GraphModule):
        return module
    try:
        return fx.symbolic_trace(module)
    except Exception as exc:  # noqa: BLE001 - a module fx cannot trace is the user's to change
        first = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else type(exc).__name__
        raise SpillHlsError(
            f"torch.fx cannot trace the module ({first}); export it with torch.export.export and "
            "import that, or write forward without data-dependent control flow"
        ) from None


def graph_of(module: nn.Module, inputs: Inputs, clip: float | None = None) -> tuple[GraphController, str]:
    """The GraphController of `module` and the input layout its graph fits."""
    gm = _traced(module)
    reasons = []
    layouts = ("bf",) if inputs.history > 1 else LAYOUTS
    for layout in layouts:
        walk = _Walk(gm, inputs, layout)
        try:
            walk.run()
        except _LayoutError as exc:
            reasons.append(f"{layout}: {exc}")
            continue
        return _controller(walk, clip), layout
    raise _refuse(f"the module's tensor shapes fit no supported layout ({reasons[0]})")


def _controller(walk: _Walk, clip: float | None) -> GraphController:
    out = walk.output
    assert out is not None
    if out.width != 1 or len(out.parts) != 1 or out.parts[0] == "input" or out.pad or out.chomp:
        raise SpillHlsError(
            f"the module's output has {out.width} values per tick; it must give one action (A)"
        )
    c = GraphController(
        walk.specs, out.parts[0], prev_action=walk.inputs.prev_action, history=walk.inputs.history, clip=clip
    )
    with torch.no_grad():
        for name, params in walk.params.items():
            mod = c.layers[name]
            for key, t in params.items():
                getattr(mod, key).copy_(t.detach().reshape(getattr(mod, key).shape))
    return c.eval()


def check_equal(
    module: Any, c: GraphController, layout: str, ticks: int = 24, batch: int = 3, seed: int = 0
) -> float:
    """Largest |module - controller| over `ticks` ticks of random errors (float64 where the module
    allows). A graph exported for one input shape (torch.export) is run at that shape."""
    fixed = _example_shape(module)
    if fixed is not None and layout != "bf":
        batch, ticks = (
            (fixed[1], fixed[0]) if layout == "tbf" else (fixed[0], fixed[2 if layout == "bft" else 1])
        )
    gen = torch.Generator().manual_seed(seed)
    e = 0.3 * torch.randn(batch, ticks, generator=gen, dtype=torch.float64)
    ref = copy.deepcopy(c).double()
    ref.reset_state(batch, torch.device("cpu"), torch.float64)
    actions, feats = [], []
    with torch.no_grad():
        for t in range(ticks):
            actions.append(ref.step_error(e[:, t]))
            feats.append(ref.last_features)
        a = torch.stack(actions, 1)
        x = torch.stack(feats, 1)  # (B, T, F)
        try:
            y = _run(copy.deepcopy(module).double(), x, layout, fixed)
        except Exception:  # noqa: BLE001 - a graph fixed to float32 (an exported program)
            y = _run(copy.deepcopy(module).float(), x.float(), layout, fixed).double()
    if y.shape[1] == 1:  # the newest step of a sequence of fixed length: the last tick only
        a = a[:, -1:]
    return float((y - a).abs().max())


def _example_shape(module: Any) -> tuple[int, ...] | None:
    """The input shape an exported graph was specialised to, or None (a traced module takes any)."""
    if (
        not isinstance(module, fx.GraphModule)
        or isinstance(module, fx.GraphModule)
        and not any(n.op == "call_module" and str(n.target).startswith("_guards") for n in module.graph.nodes)
    ):
        return None
    for n in module.graph.nodes:
        val = n.meta.get("val") if n.op == "placeholder" else None
        if val is not None and all(isinstance(d, int) for d in val.shape):
            return tuple(int(d) for d in val.shape)
    return None


def _run(m: Any, x: torch.Tensor, layout: str, fixed: tuple[int, ...] | None) -> torch.Tensor:
    b, t, f = x.shape
    if layout == "bf":
        rows = x.reshape(b * t, f)
        step = fixed[0] if fixed is not None else rows.shape[0]
        pad = (-rows.shape[0]) % step
        rows = torch.cat([rows, rows[:pad]]) if pad else rows
        y = torch.cat([m(rows[i : i + step]).reshape(-1) for i in range(0, rows.shape[0], step)])
        return y[: b * t].reshape(b, t)
    y = m(_layout(x, layout))
    if y.numel() == b * t:
        return y.reshape(t, b).T if layout == "tbf" else y.reshape(b, t)
    if fixed is not None:
        return y.reshape(b, 1)
    # the newest step only: the module on every prefix
    return torch.stack([m(_layout(x[:, : i + 1], layout)).reshape(b) for i in range(t)], 1)


def _layout(x: torch.Tensor, layout: str) -> torch.Tensor:
    return {"btf": x, "tbf": x.transpose(0, 1), "bft": x.transpose(1, 2)}[layout]


def import_module(
    module: nn.Module, inputs: str | Inputs = "error", clip: float | None = None
) -> tuple[GraphController, float]:
    """(the controller of `module`, the largest difference between the two on random ticks)."""
    spec = parse_inputs(inputs)
    if not isinstance(module, fx.GraphModule):  # (an exported program's module has no eval mode)
        module = module.eval()
    c, layout = graph_of(module, spec, clip)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # torch's deprecation remarks on copying an exported graph
        diff = check_equal(module, c, layout)
    if not diff <= CHECK_TOLERANCE:
        raise SpillHlsError(
            f"the imported graph does not reproduce the module (largest difference {diff:.3g} over "
            "24 random ticks); the module may use a pattern spill-hls reads wrongly: please report it"
        )
    return c, diff


def from_torch(
    module: nn.Module, inputs: str | Inputs = "error", clip: float | None = None
) -> GraphController:
    """A spill-hls controller computing `module` per tick (save it with spill_hls.artifact.save_model).

    `inputs`: what the module reads per tick, concatenated in this order on its feature axis:
    `error` (e = s - 1; with `history=N` the newest N errors, oldest first), then `prev_action`
    (the action applied after the previous tick, A). Its output is the action in amperes, limited
    to `clip` (and the 80 A rail). Refuses, in one line, what the IR cannot compute, and a graph
    whose float forward differs from the module's by more than CHECK_TOLERANCE.
    """
    return import_module(module, inputs, clip)[0]
