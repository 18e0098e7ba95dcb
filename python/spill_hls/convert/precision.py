"""The HLS configuration: precision per tensor class, reuse factors, tables, part and clock.

An hls4ml-shaped YAML file::

    Model:
      Precision: ap_fixed<16,6,AP_RND,AP_SAT>     # a default, or a mapping of classes
      ReuseFactor: 1
      Tables: {sigmoid: {Size: 1024, Range: 8, Indexing: round}, tanh: {Size: 1024, Range: 4}}
    LayerName:
      cell: {Precision: {accum: "ap_fixed<40,16>"}, ReuseFactor: 4, RecurrentReuseFactor: 8}
    Part: xcu50-fsvh2104-2-e
    ClockPeriod: 5

Classes: input, weight, bias, accum, activation (a layer's result / a table's input), table,
state, output. Unset classes derive from the default by the rules of rules.py (accum exact, table
2 integer bits, output at least 8). Anything unknown is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from spill_hls.convert.rules import (
    CLASSES,
    DEFAULT_CLOCK_NS,
    DEFAULT_PARTS,
    DEFAULT_PRECISION,
    DEFAULT_TABLES,
    Sum,
    accum_precision,
    class_precision,
)
from spill_hls.convert.yaml_input import read_yaml, shown
from spill_hls.errors import SpillHlsError
from spill_hls.ir import INDEXING, OPS
from spill_hls.ir.core import BACKENDS, CLOCK_MAX_NS, CLOCK_MIN_NS
from spill_hls.ir.precision import Precision, canonical, common_family
from spill_hls.targets.parts import checked_part_name


@dataclass
class TableConfig:
    size: int
    range: float
    indexing: str = "round"


@dataclass
class LayerConfig:
    precision: dict[str, str] = field(default_factory=dict)
    reuse_factor: int | None = None
    recurrent_reuse_factor: int | None = None  # a GRU's W_hh (hls4ml's RecurrentReuseFactor)


@dataclass
class HLSConfig:
    """Validated configuration; `precision_for` resolves one tensor class of one layer."""

    model: dict[str, str] = field(default_factory=dict)
    #: every layer's reuse factor, or None: "auto", chosen per layer by the estimate (convert/reuse.py)
    reuse_factor: int | None = None
    #: auto's latency target in us (None: AUTO_LATENCY_SHARE of the tick)
    latency_target_us: float | None = None
    recurrent_reuse_factor: int | None = None  # every GRU's W_hh (None: its ReuseFactor)
    layers: dict[str, LayerConfig] = field(default_factory=dict)
    tables: dict[str, TableConfig] = field(
        default_factory=lambda: {k: TableConfig(*v) for k, v in DEFAULT_TABLES.items()}
    )
    part: str | None = None  # None: the backend's default part (DEFAULT_PARTS)
    clock_period_ns: float = DEFAULT_CLOCK_NS
    backend: str = "vitis"  # "vitis" (ap_fixed) | "oneapi" (ac_fixed)
    #: an observer's latency queue depth: the run-time latency may be any value up to it
    max_latency: int = 4
    #: an observer's line slots beyond the harmonics, for ripple lines a machine adds at run time
    max_extra_lines: int = 2

    @property
    def part_name(self) -> str:
        """The part: the configured one, else the backend's default."""
        return self.part or DEFAULT_PARTS[self.backend]

    def for_building(self) -> HLSConfig:
        """A copy whose precisions are spelled ap_fixed, the family the frontend builds in (the IR
        is spelled in the backend's family at the end, `ir.for_backend`). A configuration may be
        written in either family, whatever the backend (the translation is exact; a mode the other
        family lacks is refused in one line), but not in both."""
        texts = list(self.model.values()) + [p for lc in self.layers.values() for p in lc.precision.values()]
        common_family([Precision.parse(t) for t in texts], "config: the configuration")

        def ap(d: dict[str, str]) -> dict[str, str]:
            return {k: str(Precision.parse(v).in_family("ap")) for k, v in d.items()}

        layers = {n: replace(lc, precision=ap(lc.precision)) for n, lc in self.layers.items()}
        return replace(self, model=ap(self.model), layers=layers)

    @property
    def default(self) -> str:
        return self.model.get("default", DEFAULT_PRECISION)

    def explicit(self, layer: str | None, cls: str) -> str | None:
        """The precision set for (layer, class) in the config, or None if it is left to derive."""
        if layer is not None and layer in self.layers and cls in self.layers[layer].precision:
            return self.layers[layer].precision[cls]
        return self.model.get(cls)

    def precision_for(self, layer: str | None, cls: str) -> Precision:
        """Resolved precision of a class other than accum (accum derives from its operands)."""
        chosen = self.explicit(layer, cls)
        if chosen is not None:
            return Precision.parse(chosen)
        return class_precision(cls, self.default)

    def reuse_for(self, layer: str) -> int:
        """The layer's reuse factor as configured; 1 where auto will choose it (`auto_reuse`)."""
        lc = self.layers.get(layer)
        return lc.reuse_factor if lc and lc.reuse_factor else (self.reuse_factor or 1)

    def reuse_is_auto(self, layer: str) -> bool:
        """Whether auto chooses the layer's reuse factor: no model-wide number and none of its own."""
        lc = self.layers.get(layer)
        return self.reuse_factor is None and not (lc and lc.reuse_factor)

    def recurrent_reuse_for(self, layer: str) -> int | None:
        """A GRU's W_hh reuse factor: RecurrentReuseFactor (layer, then model), else None (= ReuseFactor)."""
        lc = self.layers.get(layer)
        if lc and lc.recurrent_reuse_factor:
            return lc.recurrent_reuse_factor
        if lc and lc.reuse_factor and self.recurrent_reuse_factor is None:
            return None  # the layer's own ReuseFactor then covers both matrices
        return self.recurrent_reuse_factor

    def check_layers(self, known: dict[str, str]) -> None:
        """Refuse LayerName entries that name no layer, or classes the layer does not have."""
        recurrent = " or ".join(op for op, cls in OPS.items() if cls.RECURRENT)
        if self.recurrent_reuse_factor is not None and not any(OPS[op].RECURRENT for op in known.values()):
            raise SpillHlsError(
                "config: RecurrentReuseFactor (--recurrent-reuse-factor): the model has no "
                f"{recurrent} layer, so no recurrent matrix"
            )
        for name, lc in self.layers.items():
            if name not in known:
                raise SpillHlsError(f"config: LayerName.{name}: no such layer (layers: {', '.join(known)})")
            allowed = OPS[known[name]].CLASSES  # the classes the op takes
            if lc.recurrent_reuse_factor is not None and not OPS[known[name]].RECURRENT:
                raise SpillHlsError(
                    f"config: LayerName.{name}.RecurrentReuseFactor: only a {recurrent} layer has a "
                    "recurrent matrix"
                )
            for cls in lc.precision:
                if cls not in allowed:
                    raise SpillHlsError(
                        f"config: LayerName.{name}.Precision.{cls}: a {known[name]} layer has "
                        f"{', '.join(allowed)}"
                    )


def resolve_accum(cfg: HLSConfig, layer: str, sums: list[Sum], warnings: list[str]) -> Precision:
    """The layer's accumulator under `cfg` (rules.accum_precision: the configured one or the exact width)."""
    return accum_precision(cfg.explicit(layer, "accum"), layer, sums, warnings)


# ----- YAML
_TOP_KEYS = {"Model", "LayerName", "Part", "ClockPeriod"}
#: What an hls4ml key or class is here, for the refusal of one (docs/config.md).
HLS4ML_HINTS = {
    "Strategy": ": spill-hls picks each layer's reuse factor (ReuseFactor: auto) or takes yours",
    "IOType": ": the ports are fixed, one sample in and one action word out per tick",
    "LayerType": ": configure layers by name (LayerName)",
    "result": ": hls4ml's result is activation here, or output for the action",
}
_MODEL_KEYS = {"Precision", "ReuseFactor", "RecurrentReuseFactor", "LatencyTargetUs", "Tables"}
_LAYER_KEYS = {"Precision", "ReuseFactor", "RecurrentReuseFactor"}
_TABLE_KEYS = {"Size", "Range", "Indexing"}


def _mapping(v: Any, where: str) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise SpillHlsError(f"config: {where} must be a mapping, got {type(v).__name__}")
    return v


def _keys(d: dict[str, Any], allowed: set[str], where: str) -> None:
    for k in d:
        if k not in allowed:
            known = ", ".join(sorted(allowed))
            hint = HLS4ML_HINTS.get(str(k), "")
            raise SpillHlsError(
                f"config: {where}: unknown key {shown(k)} (known: {known}){hint}; see docs/config.md"
            )


def _posint(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise SpillHlsError(f"config: {where} must be a positive integer, got {shown(v)}")
    return v


def _reuse(v: Any, where: str) -> int | None:
    """A reuse factor: a positive integer, or "auto" (None: chosen per layer by the estimate)."""
    if v == "auto":
        return None
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise SpillHlsError(f"config: {where} must be a positive integer or 'auto', got {shown(v)}")
    return v


def _latency_target(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0.0 < v <= 1e6) or not math.isfinite(v):
        raise SpillHlsError(f"config: {where} must be a latency in us in (0, 1e6], got {shown(v)}")
    return float(v)


def _precisions(v: Any, where: str, allowed: tuple[str, ...]) -> dict[str, str]:
    if isinstance(v, str):
        return {"default": canonical(v)}
    out = {}
    for k, p in _mapping(v, where).items():
        if k not in allowed:
            hint = HLS4ML_HINTS.get(str(k), "")
            known = ", ".join(allowed)
            raise SpillHlsError(
                f"config: {where}: unknown class {shown(k)} (known: {known}){hint}; see docs/config.md"
            )
        if not isinstance(p, str):
            raise SpillHlsError(f"config: {where}.{k} must be a precision string, got {shown(p)}")
        try:
            out[k] = canonical(p)
        except SpillHlsError as exc:
            raise SpillHlsError(f"config: {where}.{k}: {exc}") from None
    return out


def _section(d: dict[Any, Any], key: str, prefix: str = "") -> dict[Any, Any]:
    """The mapping under `key` ({} when absent or empty, `Key:` alone); `Key: 0`, `false` or `[]`
    were read as empty (L5) and are refused as not a mapping."""
    v = d.get(key)
    return {} if v is None else _mapping(v, prefix + key)


def config_from_dict(d: Any, where: str = "config") -> HLSConfig:
    """Validate an hls4ml-shaped mapping into an HLSConfig."""
    cfg = HLSConfig()
    if d is None:
        return cfg
    d = _mapping(d, where)
    _keys(d, _TOP_KEYS, "top level")
    model = _section(d, "Model")
    _keys(model, _MODEL_KEYS, "Model")
    if "Precision" in model:
        cfg.model = _precisions(model["Precision"], "Model.Precision", CLASSES)
    if "ReuseFactor" in model:
        cfg.reuse_factor = _reuse(model["ReuseFactor"], "Model.ReuseFactor")
    if "LatencyTargetUs" in model:
        cfg.latency_target_us = _latency_target(model["LatencyTargetUs"], "Model.LatencyTargetUs")
    if "RecurrentReuseFactor" in model:
        cfg.recurrent_reuse_factor = _posint(model["RecurrentReuseFactor"], "Model.RecurrentReuseFactor")
    for fn, td in _section(model, "Tables", "Model.").items():
        if fn not in DEFAULT_TABLES:
            raise SpillHlsError(f"config: Model.Tables: unknown table {shown(fn)} (known: sigmoid, tanh)")
        td = _mapping(td, f"Model.Tables.{fn}")
        _keys(td, _TABLE_KEYS, f"Model.Tables.{fn}")
        t = cfg.tables[fn]
        if "Size" in td:
            t.size = _table_size(td["Size"], f"Model.Tables.{fn}.Size")
        if "Range" in td:
            t.range = _table_range(td["Range"], f"Model.Tables.{fn}.Range")
        if "Indexing" in td:
            if td["Indexing"] not in INDEXING:
                raise SpillHlsError(
                    f"config: Model.Tables.{fn}.Indexing must be one of {', '.join(INDEXING)}"
                )
            t.indexing = td["Indexing"]
    for name, ld in _section(d, "LayerName").items():
        ld = _mapping(ld, f"LayerName.{name}")
        _keys(ld, _LAYER_KEYS, f"LayerName.{name}")
        lc = LayerConfig()
        if "Precision" in ld:
            lc.precision = _precisions(ld["Precision"], f"LayerName.{name}.Precision", CLASSES[1:])
            if "default" in lc.precision:
                raise SpillHlsError(f"config: LayerName.{name}.Precision must map classes to precisions")
        if "ReuseFactor" in ld:
            lc.reuse_factor = _posint(ld["ReuseFactor"], f"LayerName.{name}.ReuseFactor")
        if "RecurrentReuseFactor" in ld:
            lc.recurrent_reuse_factor = _posint(
                ld["RecurrentReuseFactor"], f"LayerName.{name}.RecurrentReuseFactor"
            )
        cfg.layers[str(name)] = lc
    if "Part" in d:
        try:
            cfg.part = checked_part_name(d["Part"])
        except SpillHlsError as exc:
            raise SpillHlsError(f"config: Part: {exc}") from None
    if "ClockPeriod" in d:
        cfg.clock_period_ns = _clock(d["ClockPeriod"], "ClockPeriod")
    return cfg


def config_record(cfg: HLSConfig) -> dict[str, Any]:
    """`cfg` as the mapping `config_from_dict` reads back to an equal HLSConfig, with the backend
    beside it: what ir.json records of its conversion, so that `verify` can convert again."""
    model: dict[str, Any] = {
        "Precision": dict(cfg.model),
        "ReuseFactor": "auto" if cfg.reuse_factor is None else cfg.reuse_factor,
        "Tables": {
            fn: {"Size": t.size, "Range": t.range, "Indexing": t.indexing} for fn, t in cfg.tables.items()
        },
    }
    if cfg.latency_target_us is not None:
        model["LatencyTargetUs"] = cfg.latency_target_us
    if cfg.recurrent_reuse_factor is not None:
        model["RecurrentReuseFactor"] = cfg.recurrent_reuse_factor
    layers: dict[str, Any] = {}
    for name, lc in cfg.layers.items():
        entry: dict[str, Any] = {"Precision": dict(lc.precision)}
        if lc.reuse_factor is not None:
            entry["ReuseFactor"] = lc.reuse_factor
        if lc.recurrent_reuse_factor is not None:
            entry["RecurrentReuseFactor"] = lc.recurrent_reuse_factor
        layers[name] = entry
    hls: dict[str, Any] = {"Model": model, "LayerName": layers, "ClockPeriod": cfg.clock_period_ns}
    if cfg.part is not None:
        hls["Part"] = cfg.part
    return {"backend": cfg.backend, "hls": hls}


def config_from_record(record: Any, where: str = "ir.json source.config") -> HLSConfig:
    """The HLSConfig of a `config_record` (validated as a YAML config is); one line if it is bad."""
    if not isinstance(record, dict) or set(record) != {"backend", "hls"}:
        raise SpillHlsError(f"{where}: expected an object of 'backend' and 'hls'")
    try:
        cfg = config_from_dict(record["hls"])
    except SpillHlsError as exc:
        raise SpillHlsError(f"{where}: {exc}") from None
    backend = record["backend"]
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise SpillHlsError(f"{where}: backend {shown(backend)} (known: {', '.join(BACKENDS)})")
    cfg.backend = backend
    return cfg


def _table_size(v: Any, where: str) -> int:
    n = _posint(v, where)
    if n < 2 or n & (n - 1) or n > 1 << 16:
        raise SpillHlsError(f"config: {where} must be a power of two in [2, 65536], got {n}")
    return n


def _table_range(r: Any, where: str) -> float:
    ok = (
        not isinstance(r, bool)
        and isinstance(r, (int, float))
        and math.isfinite(r)
        and r >= 1
        and int(r) == r
        and not int(r) & (int(r) - 1)
    )
    if not ok:
        raise SpillHlsError(f"config: {where} must be a power of two >= 1, got {shown(r)}")
    return float(r)


def _clock(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not CLOCK_MIN_NS <= v < CLOCK_MAX_NS:
        raise SpillHlsError(
            f"config: {where} must be a clock period in ns in [{CLOCK_MIN_NS:g}, "
            f"{CLOCK_MAX_NS:g}), got {shown(v)}"
        )
    return float(v)


def load_config(path: str | Path | None) -> HLSConfig:
    """Read and validate a YAML config (None: all defaults)."""
    if path is None:
        return HLSConfig()
    p = Path(path)
    d = read_yaml(p)
    try:
        return config_from_dict(d)
    except SpillHlsError as exc:
        raise SpillHlsError(f"{p}: {exc}") from None


def apply_overrides(
    cfg: HLSConfig,
    precision: str | None = None,
    reuse_factor: int | str | None = None,
    table_size: int | None = None,
    part: str | None = None,
    clock_period_ns: float | None = None,
    recurrent_reuse_factor: int | None = None,
    latency_target_us: float | None = None,
    backend: str | None = None,
) -> HLSConfig:
    """Command-line options override the file's Model-level settings."""
    if backend is not None:
        if backend not in BACKENDS:
            raise SpillHlsError(f"--backend: unknown backend {shown(backend)} (known: {', '.join(BACKENDS)})")
        cfg.backend = backend
    if precision is not None:
        cfg.model["default"] = canonical(precision)
    if reuse_factor is not None:
        cfg.reuse_factor = _reuse(reuse_factor, "--reuse-factor")
    if latency_target_us is not None:
        cfg.latency_target_us = _latency_target(latency_target_us, "--latency-target-us")
    if recurrent_reuse_factor is not None:
        cfg.recurrent_reuse_factor = _posint(recurrent_reuse_factor, "--recurrent-reuse-factor")
    if table_size is not None:
        for t in cfg.tables.values():
            t.size = _table_size(table_size, "--table-size")
    if part is not None:
        try:
            cfg.part = checked_part_name(part)
        except SpillHlsError as exc:
            raise SpillHlsError(f"--part: {exc}") from None
    if clock_period_ns is not None:
        cfg.clock_period_ns = _clock(clock_period_ns, "--clock-period")
    return cfg
