"""model.pt (a TorchController) -> IR, with the precision config applied; refuses what it cannot represent.

One builder per controller kind; each names its layers as the torch module does (embed_error,
cell, head, conv0.., pid), so `LayerName:` overrides use the names a user sees in the model.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from spill_hls.artifact import controller_from_artifact, model_sha256, read_artifact, resolve_model_path
from spill_hls.controllers import (
    KINDS,
    GRUController,
    PIDController,
    TCNController,
    TorchController,
    limit_action,
)
from spill_hls.controllers.observer import HarmonicObserver
from spill_hls.controllers.residual import ACTION_SCALE, ObserverResidual
from spill_hls.controllers.tcn import MAX_RECEPTIVE_FIELD
from spill_hls.convert.observer_values import observer_values
from spill_hls.convert.precision import HLSConfig, config_record, resolve_accum
from spill_hls.convert.reuse import auto_reuse
from spill_hls.convert.rules import difference_precision, integrator_precision
from spill_hls.emulator import check_runs
from spill_hls.errors import SpillHlsError
from spill_hls.ir import IR, Const, Output, Target, Tensor, validate
from spill_hls.ir.ir import for_backend
from spill_hls.ir.ops.clip import Clip
from spill_hls.ir.ops.conv1d_stream import Conv1DStream, buffer_length
from spill_hls.ir.ops.dense import Dense
from spill_hls.ir.ops.gru import GRU
from spill_hls.ir.ops.observer import Observer
from spill_hls.ir.ops.pid import PID
from spill_hls.ir.precision import Precision
from spill_hls.ir.tables import build_table


class _Builder:
    """Collects tensors, layers and warnings while one controller is translated."""

    def __init__(self, cfg: HLSConfig) -> None:
        self.cfg = cfg
        self.tensors: list[Tensor] = []
        self.warnings: list[str] = []
        self.input = cfg.precision_for(None, "input")
        self.out = cfg.precision_for(None, "output")
        if self.input.lsb >= 1.0:  # s is about 1: every sample would read as 0, 1 or 2
            raise SpillHlsError(
                f"input precision {self.input} has an LSB of {self.input.lsb:g}: it cannot resolve the "
                f"intensity (about 1); give it fraction bits (W above I, e.g. ap_fixed<16,6>)"
            )
        self.tensor("e", 1, self.input, "input")

    def tensor(self, name: str, size: int, precision: Precision, role: str) -> str:
        self.tensors.append(Tensor(name=name, size=size, precision=precision, role=role))
        return name

    def const(
        self,
        values: torch.Tensor | np.ndarray | list[float],
        shape: list[int],
        precision: Precision,
        where: str,
    ) -> Const:
        arr = np.asarray(torch.as_tensor(values).detach().double().cpu().numpy(), dtype=np.float64).reshape(
            -1
        )
        if not np.all(np.isfinite(arr)):
            raise SpillHlsError(f"{where}: the model holds non-finite values (NaN or infinity)")
        f = precision
        if f.width > 53:
            raise SpillHlsError(
                f"{where}: {f} is wider than 53 bits (the most IR version 1 allows for a constant)"
            )
        over = int(np.sum((arr > f.max_value) | (arr < f.min_value)))
        if over:
            self.warnings.append(
                f"{where}: {over} of {arr.size} values lie outside {f} "
                f"([{f.min_value:g}, {f.max_value:g}]) and {'saturate' if f.saturates else 'wrap'}"
            )
        source = [float(v) for v in arr]
        return Const(shape=list(shape), precision=f, source=source, raw=f.quantize_raw(arr))

    def result(self, layer: str, final: bool) -> Precision:
        """A layer's result precision: its `activation` class; the final layer's defaults to the output's."""
        if final and self.cfg.explicit(layer, "activation") is None:
            return self.out
        return self.cfg.precision_for(layer, "activation")

    def dense(
        self,
        name: str,
        lin: torch.nn.Linear,
        inputs: list[str],
        activation: str,
        final: bool,
        result: Precision | None = None,
    ) -> Dense:
        """A dense layer; its result precision is `result` if given, else `self.result(...)`."""
        x = self.tensors_by_name(inputs)
        w_p = self.cfg.precision_for(name, "weight")
        b_p = self.cfg.precision_for(name, "bias") if lin.bias is not None else None
        n_in, n_out = lin.in_features, lin.out_features
        accum = resolve_accum(self.cfg, name, [([(w_p, x, n_in)], b_p)], self.warnings)
        out = self.tensor(f"{name}_out", n_out, result or self.result(name, final), "activation")
        bias = None if lin.bias is None or b_p is None else self.const(lin.bias, [n_out], b_p, f"{name}.bias")
        return Dense(
            name=name,
            inputs=inputs,
            output=out,
            n_in=n_in,
            n_out=n_out,
            activation=activation,
            reuse_factor=self.cfg.reuse_for(name),
            accum=accum,
            weight=self.const(lin.weight, [n_out, n_in], w_p, f"{name}.weight"),
            bias=bias,
        )

    def clip(self, name: str, x: str, lo: float, hi: float, result: Precision | None = None) -> Clip:
        """Clamp tensor `x` to [lo, hi] element-wise; the result (class `activation` if set, else
        `result`, else the input's precision) holds the bounds."""
        if not lo <= hi:
            raise SpillHlsError(f"{name}: clip bounds [{lo:g}, {hi:g}] have lo > hi")
        x_p = self.tensors_by_name([x])
        chosen = self.cfg.explicit(name, "activation")
        p = (result or x_p) if chosen is None else Precision.parse(chosen)
        n = next(t.size for t in self.tensors if t.name == x)
        return Clip(
            name=name,
            inputs=[x],
            output=self.tensor(f"{name}_out", n, p, "activation"),
            n_in=n,
            reuse_factor=self.cfg.reuse_for(name),
            accum=p,
            bounds=self.const(np.array([lo, hi]), [2], p, f"{name}.bounds"),
        )

    def tensors_by_name(self, names: list[str]) -> Precision:
        precisions = {t.precision for t in self.tensors if t.name in names}
        if len(precisions) != 1:
            raise SpillHlsError(
                f"config: the inputs {', '.join(names)} must share one precision "
                f"(got {', '.join(sorted(map(str, precisions)))})"
            )
        return precisions.pop()

    def output(self, source: str, clip: float | None, feedback: str | None) -> Output:
        # the float model's own output stage, asked for its limit: min(clip, the 80 A rail)
        bound = float(limit_action(torch.tensor(math.inf, dtype=torch.float64), clip))
        f = self.out
        if not f.signed:
            raise SpillHlsError(f"output precision {f} must be signed (actions are +- amperes)")
        raw = f.with_modes("AP_TRN", "AP_SAT").quantize_raw([bound])[0]
        if raw == 0:  # every action would be 0 A
            raise SpillHlsError(
                f"output precision {f} cannot hold an action: its LSB {f.lsb:g} A is above the "
                f"{bound:g} A bound (W={f.width} bits with I={f.integer} integer bits: swapped?)"
            )
        if bound - raw * f.lsb > f.lsb:
            self.warnings.append(f"output: {f} reaches only {raw * f.lsb:g} A of the {bound:g} A bound")
        return Output(source=source, precision=f, bound=bound, bound_raw=int(raw), feedback=feedback)


def _gru(c: GRUController, b: _Builder) -> tuple[list[Any], list[Any], str, str | None]:
    h = c.hidden
    a_prev = b.tensor("a_prev", 1, b.out, "state")
    first: list[Any] = []
    if (bounds := getattr(c, "error_clip", None)) is not None:  # a GRU that clamps its error: (lo, hi)
        first.append(b.clip("error_clip", "e", float(bounds[0]), float(bounds[1])))
    emb_e = b.dense("embed_error", c.embed_error, [first[-1].output if first else "e"], "linear", False)
    emb_a = b.dense("embed_action", c.embed_action, [a_prev], "linear", False)
    gru, tables = _gru_cell(
        b, c.cell, [emb_e.output, emb_a.output], 2 * h, c.cell.weight_ih, "cell.weight_ih"
    )
    hid = gru.output
    head = b.dense("head", c.head, [hid], "linear", True)
    return [*first, emb_e, emb_a, gru, head], tables, head.output, a_prev


def _gru_cell(
    b: _Builder,
    cell: torch.nn.GRUCell,
    inputs: list[str],
    n_in: int,
    w_ih: torch.Tensor,
    where: str,
    name: str = "cell",
    state: str = "h",
) -> tuple[GRU, list[Any]]:
    """The GRU layer `name` (state tensor `state`) on `inputs` (n_in values) with input matrix
    `w_ih`, and its sigmoid and tanh tables, at the config's precisions for `name`."""
    cfg, h = b.cfg, cell.hidden_size
    x_p = b.tensors_by_name(inputs)
    w_p, b_p = cfg.precision_for(name, "weight"), cfg.precision_for(name, "bias")
    st_p, act_p, tab_p = (cfg.precision_for(name, k) for k in ("state", "activation", "table"))
    accum = resolve_accum(cfg, name, [([(w_p, x_p, n_in)], b_p), ([(w_p, st_p, h)], b_p)], b.warnings)
    hid = b.tensor(state, h, st_p, "state")
    tables = [
        build_table(fn, cfg.tables[fn].size, cfg.tables[fn].range, cfg.tables[fn].indexing, act_p, tab_p)
        for fn in ("sigmoid", "tanh")
    ]
    gru = GRU(
        name=name,
        inputs=inputs,
        output=hid,
        n_in=n_in,
        hidden=h,
        reuse_factor=cfg.reuse_for(name),
        recurrent_reuse_factor=cfg.recurrent_reuse_for(name),
        accum=accum,
        activation=act_p,
        table=tab_p,
        w_ih=b.const(w_ih, [3 * h, n_in], w_p, where),
        w_hh=b.const(cell.weight_hh, [3 * h, h], w_p, f"{name}.weight_hh"),
        b_ih=b.const(cell.bias_ih, [3 * h], b_p, f"{name}.bias_ih"),
        b_hh=b.const(cell.bias_hh, [3 * h], b_p, f"{name}.bias_hh"),
    )
    return gru, tables


def _tcn(c: TCNController, b: _Builder) -> tuple[list[Any], list[Any], str, str | None]:
    if c.receptive_field > MAX_RECEPTIVE_FIELD:
        raise SpillHlsError(f"TCN receptive field {c.receptive_field} exceeds {MAX_RECEPTIVE_FIELD} samples")
    layers: list[Any] = []
    inputs = ["e"]
    cfg = b.cfg
    a_prev = None
    if c.feedback:  # the first layer reads [e, previous action]: both cast to one precision
        a_prev = b.tensor("a_prev", 1, b.out, "state")
        layers = _feedback_inputs(b, a_prev)
        inputs = [ly.output for ly in layers]
    for i, conv in enumerate(c.convs):
        assert isinstance(conv, torch.nn.Conv1d)  # (ModuleList items are typed Module)
        name = f"conv{i}"
        if conv.padding != (0,) or conv.stride != (1,) or conv.groups != 1 or conv.bias is None:
            raise SpillHlsError(f"{name}: only stride 1, no padding, groups 1, with bias is supported")
        d, k = int(conv.dilation[0]), int(conv.kernel_size[0])
        c_in, c_out = conv.in_channels, conv.out_channels
        x_p = b.tensors_by_name(inputs)
        buf = b.tensor(f"{name}_buf", c_in * buffer_length(k, d), x_p, "state")
        w_p, b_p = cfg.precision_for(name, "weight"), cfg.precision_for(name, "bias")
        accum = resolve_accum(cfg, name, [([(w_p, x_p, c_in * k)], b_p)], b.warnings)
        out = b.tensor(f"{name}_out", c_out, cfg.precision_for(name, "activation"), "activation")
        layers.append(
            Conv1DStream(
                name=name,
                inputs=inputs,
                output=out,
                buffer=buf,
                c_in=c_in,
                c_out=c_out,
                kernel_size=k,
                dilation=d,
                activation="relu",
                reuse_factor=cfg.reuse_for(name),
                accum=accum,
                weight=b.const(conv.weight, [c_out, c_in, k], w_p, f"{name}.weight"),
                bias=b.const(conv.bias, [c_out], b_p, f"{name}.bias"),
            )
        )
        inputs = [out]
    head = b.dense("head", c.head, inputs, "linear", True)
    return [*layers, head], [], head.output, a_prev


def _feedback_inputs(b: _Builder, a_prev: str) -> list[Clip]:
    """A feedback TCN's two input channels, the error and the previous action, as `clip` layers
    (`error_in`, `action_in`) into one precision: the input's fraction bits and the wider of the
    input's and the output's integer bits (unless the config sets their `activation`), so that
    neither loses a bit and the line buffer holds both; the bounds are that precision's range."""
    e_p, a_p = b.input, b.out
    integer, frac = max(e_p.integer, a_p.integer), max(e_p.frac, a_p.frac)
    common = Precision.of(True, integer + frac, integer, e_p.quant, e_p.overflow, family=e_p.family)
    lo, hi = common.min_value, common.max_value
    return [
        b.clip("error_in", "e", lo, hi, common),
        b.clip("action_in", a_prev, lo, hi, common),
    ]


def _pid(c: PIDController, b: _Builder) -> tuple[list[Any], list[Any], str, str | None]:
    if c.gp.numel() != 1 or c.gi.numel() != 1 or c.gd.numel() != 1:
        raise SpillHlsError(
            f"a PID with {c.gp.numel()} gain triplets (a grid-search batch) cannot be converted; "
            "save one triplet"
        )
    cfg = b.cfg
    w_p, st_p = cfg.precision_for("pid", "weight"), cfg.precision_for("pid", "state")
    if cfg.explicit("pid", "state") is None:  # the default integrator holds its limit
        st_p = integrator_precision(st_p, c.integral_limit)
    integral = b.tensor("integral", 1, st_p, "state")
    prev_e = b.tensor("prev_e", 1, b.input, "state")
    de_p = difference_precision(b.input)
    accum = resolve_accum(
        cfg, "pid", [([(w_p, b.input, 1), (w_p, st_p, 1), (w_p, de_p, 1)], None)], b.warnings
    )
    out = b.tensor("pid_out", 1, b.out, "activation")
    gains = b.const(torch.cat([c.gp, c.gi, c.gd]), [3], w_p, "pid.gains")
    limit = b.const([c.integral_limit], [1], st_p, "pid.integral_limit")
    pid = PID(
        name="pid",
        inputs=["e"],
        output=out,
        integral=integral,
        prev_error=prev_e,
        accum=accum,
        gains=gains,
        integral_limit=limit,
        reuse_factor=cfg.reuse_for("pid"),
    )
    return [pid], [], out, None


def _observer(c: HarmonicObserver, b: _Builder) -> tuple[list[Any], list[Any], str, str | None]:
    """The fixed harmonic observer as one float32 op; its constants from the SpillConfig it was
    built for, by the model's own functions (the screening map, the ramp, the transit filter)."""
    op = _observer_op(c, b)
    return [op], [], op.output, op.prev_action


def _observer_gru(c: ObserverResidual, b: _Builder) -> tuple[list[Any], list[Any], str, str | None]:
    """The observer + residual GRU: the observer's action `base`, the GRU on [e, base/4, prev/4]
    (the embedding folded into the cell's input matrix, identity dense layers bringing e and the
    two actions to one precision), a = base + head(h) as a dense of weights [1, 1]."""
    obs = _observer_op(c.observer, b)
    one = _linear(torch.ones(1, 1))
    emb_e = b.dense("embed_error", one, ["e"], "linear", False)
    scale = torch.eye(2, dtype=torch.float64) / ACTION_SCALE
    emb_a = b.dense("embed_action", _linear(scale), [obs.output, obs.prev_action], "linear", False)
    w_in = c.cell.weight_ih.detach().double() @ c.embed.weight.detach().double()  # (3H, 3)
    gru, tables = _gru_cell(b, c.cell, [emb_e.output, emb_a.output], 3, w_in, "cell.weight_ih @ embed.weight")
    hid, cfg = gru.output, b.cfg
    # the residual is amperes like the observer's action, which it is added to: the output
    # precision, unless the head's own LayerName entry sets another (then the sum refuses the two)
    lc = cfg.layers.get("head")
    own = lc is not None and "activation" in lc.precision
    head = b.dense("head", c.head, [hid], "linear", True, None if own else b.out)
    total = b.dense("residual_sum", _linear(torch.ones(1, 2)), [obs.output, head.output], "linear", True)
    return [obs, emb_e, emb_a, gru, head, total], tables, total.output, obs.prev_action


def _linear(weight: torch.Tensor) -> torch.nn.Linear:
    """A bias-free Linear holding `weight` (the fixed parts of a controller, as dense layers)."""
    lin = torch.nn.Linear(weight.shape[1], weight.shape[0], bias=False, dtype=torch.float64)
    with torch.no_grad():
        lin.weight.copy_(weight)
    return lin


#: The longest spill (control cycles) an observer design is built for: its programmed ramp, its
#: test vectors and verify's closed loop all grow with it; a model's own SpillConfig may say up to
#: 10^6 (L18: a convert of hours). The Mu2e spill is 430 cycles.
MAX_CYCLES = 1000


def _observer_op(c: HarmonicObserver, b: _Builder) -> Observer:
    """The observer's op, its output (the action) and its `prev_action` state tensor: the design's
    sizes (a latency queue of HLSConfig.max_latency, max_extra_lines line slots beyond the
    harmonics) with the model's machine's constants (convert/observer_values.py)."""
    cfg = c.config
    if cfg.cycles > MAX_CYCLES:  # the test vectors and the ramp grow with it (L18: hours)
        raise SpillHlsError(
            f"observer: its machine's spill has {cfg.cycles} control cycles; convert builds designs "
            f"for spills of at most {MAX_CYCLES} (the Mu2e spill has 430)"
        )
    if cfg.latency > b.cfg.max_latency:
        raise SpillHlsError(
            f"observer: latency {cfg.latency} above --max-latency {b.cfg.max_latency}; convert with "
            f"--max-latency {cfg.latency} or more"
        )
    if len(cfg.extra_lines) > b.cfg.max_extra_lines:
        raise SpillHlsError(
            f"observer: {len(cfg.extra_lines)} extra ripple lines above --max-extra-lines "
            f"{b.cfg.max_extra_lines}"
        )
    v = observer_values(c, len(cfg.harmonics) + b.cfg.max_extra_lines)
    prev = b.tensor("a_prev", 1, b.out, "state")
    out = b.tensor("observer_out", 1, b.out, "activation")
    sizes = ("cycles", "substeps", "compartments", "hypotheses")
    op = Observer(
        name="observer",
        inputs=["e"],
        output=out,
        prev_action=prev,
        reuse_factor=1,  # set below, from the op's product count
        accum=b.out,
        max_latency=b.cfg.max_latency,
        lines=len(cfg.harmonics) + b.cfg.max_extra_lines,
        **{k: v[k] for k in sizes},
        **{k: v[k] for k in ("latency", *Observer.SCALARS, *Observer.ARRAYS)},
    )
    op.reuse_factor = _observer_reuse(b.cfg, op)
    return op


#: Float multiply-add lanes of the observer by default: 4 fmul + 4 fadd (20 DSPs) do a tick's
#: ~2 x 10^4 products in about 5,000 cycles, 25 us of the 100 us tick at 5 ns.
OBSERVER_LANES = 4


def _observer_reuse(cfg: HLSConfig, op: Observer) -> int:
    """The observer's reuse factor: its own LayerName entry, else a model-wide one above 1, else
    its products over OBSERVER_LANES (reuse 1, the fixed-point default, would be a float multiplier
    per product: some 10^5 DSPs)."""
    lc = cfg.layers.get(op.name)
    if lc is not None and lc.reuse_factor:
        return lc.reuse_factor
    if cfg.reuse_factor is not None and cfg.reuse_factor > 1:
        return cfg.reuse_factor
    return math.ceil(op.products() / OBSERVER_LANES)


def _graph(c: Any, b: _Builder) -> tuple[list[Any], list[Any], str, str | None]:
    """A user's own network (controllers/graph.py), built in convert/graph_build.py."""
    from spill_hls.convert.graph_build import build_graph  # (it builds on this module's parts)

    return build_graph(c, b)


#: One builder per controller kind: (layers, tables, the output's source tensor, its feedback tensor).
_BUILDERS: dict[str, Callable[[Any, _Builder], tuple[list[Any], list[Any], str, str | None]]] = {
    "gru": _gru,
    "tcn": _tcn,
    "pid": _pid,
    "observer": _observer,
    "observer-gru": _observer_gru,
    "graph": _graph,
}


def build_ir(
    controller: TorchController, cfg: HLSConfig, name: str, source: dict[str, Any] | None = None
) -> IR:
    """Translate a controller under `cfg`; refuses with one line what the kernels cannot compute."""
    if controller.kind not in _BUILDERS:
        raise SpillHlsError(
            f"cannot convert a {controller.kind!r} controller (supported: {', '.join(_BUILDERS)})"
        )
    b = _Builder(cfg.for_building())
    layers, tables, y, feedback = _BUILDERS[controller.kind](controller, b)
    cfg.check_layers({ly.name: ly.op for ly in layers})
    ir = IR(
        name=name,
        kind=controller.kind,
        input_precision=b.input,
        tensors=b.tensors,
        layers=layers,
        tables=tables,
        output=b.output(y, controller.clip, feedback),
        target=Target(part=cfg.part_name, clock_period_ns=cfg.clock_period_ns),
        source={**(source or {}), "config": config_record(cfg)},  # verify converts again with it
        warnings=b.warnings,
    )
    ir = for_backend(ir, cfg.backend)  # spelled in the backend's family: the same words
    choice = auto_reuse(ir, cfg)  # the layers whose reuse factor is "auto": fewest DSPs within the target
    if choice is not None:
        ir.source["reuse"] = choice.record()
    validate(ir)
    check_runs(ir)  # what only the emulator knows, by its own rule
    return ir


def _check_layers_known(payload: dict[str, Any]) -> None:
    """Refuse tensors the declared architecture does not have (an unknown layer), naming them."""
    try:
        kind: Any = KINDS[payload["kind"]]
        expected = set(kind(clip=payload.get("clip"), **payload["hyperparameters"]).state_dict())
    except (TypeError, ValueError):
        return  # controller_from_artifact gives the architecture's own refusal
    got = set(payload["state_dict"])
    if got - expected:
        unknown = ", ".join(sorted(got - expected)[:4])
        raise SpillHlsError(
            f"model holds layers a {payload['kind']} controller does not have ({unknown}); "
            "refusing to guess how to convert them"
        )
    if expected - got:
        raise SpillHlsError(
            f"model lacks tensors of a {payload['kind']} controller ({', '.join(sorted(expected - got)[:4])})"
        )


def load_for_convert(spec: str | Path) -> tuple[TorchController, dict[str, Any], str]:
    """(controller, source description, project name) of a model file or `builtin:NAME`."""
    path = resolve_model_path(spec)
    payload = read_artifact(spec)
    _check_layers_known(payload)
    controller = controller_from_artifact(payload)
    source = {
        "model": str(spec),
        "sha256": model_sha256(path),
        "kind": payload["kind"],
        "hyperparameters": payload["hyperparameters"],
        "clip": payload.get("clip"),
        "provenance": {
            k: v for k, v in payload["provenance"].items() if isinstance(v, (str, int, float, bool))
        },
    }
    # The name becomes C++, CMake and Tcl identifiers: ASCII letters, digits and '_' only.
    name = "".join(ch if ch.isascii() and ch.isalnum() else "_" for ch in path.stem)[:64] or "controller"
    return controller, source, name
