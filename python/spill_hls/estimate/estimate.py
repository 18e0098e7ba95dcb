"""Latency and resource estimates of a converted controller, from the IR alone (no vendor tool).

The model follows the kernels (hls_templates/firmware/ops/<op>.h) as the pragmas build them, with
the multipliers the backend's schedule builds (hls/backends: Vitis's pipeline shares them as the
reuse factor asks, oneAPI's loop unrolls may build fewer, and the estimate says where):
- a matrix-vector product of P products at reuse factor R runs on M = ceil(P / R) multipliers,
  each used ceil(P / M) times in successive cycles; its weights sit in M ROM banks (the cyclic
  ARRAY_PARTITION), each read once a cycle;
- element-wise products (the GRU's gate mixing) read registers, not ROM banks, so nothing
  serialises them: one multiplier each (as the public hls4ml anchor shows: 3H of them there);
- every table lookup in the unrolled gate loop has its own ROM port: a dual-port copy of the
  table per two lookups (the anchor's 64 + 32 sigmoid/tanh BRAMs for H = 64 show this);
- layers run one after another in the top function, which is called once per 100 us tick.
A multiplier whose operands fit one DSP (27x18 signed on a DSP48E2) costs one, wider ones
cascade several, and a product with an operand narrower than NARROW_BITS is built from LUTs.
At reuse factor 1 every weight is a constant of its product and is costed by value (csd.py):
fabric adder trees, no ROM, no register per product. Each constant is either a physical figure
(stated) or calibrated to the public anchor in DESIGN.md (said so where it is);
bench/bench_estimate.py states the error against it and against the public reports of
tests/data/synthesis_reports.json (bands.py).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from spill_hls.errors import SpillHlsError
from spill_hls.estimate import hls4ml
from spill_hls.estimate.bands import ERROR_BANDS
from spill_hls.estimate.ops import RULES
from spill_hls.estimate.primitives import (
    CLOCK_UNCERTAINTY,
    T_MUX_NS,
    TOP_OVERHEAD_CYCLES,
    Ctx,
    CyclePath,
    LayerEstimate,
    t_add,
)
from spill_hls.ir import IR, Op
from spill_hls.targets.parts import lookup_part

BUDGET_US = 100.0


@dataclass
class Estimate:
    """The whole controller on `part` at `clock_period_ns`, against the tick budget."""

    name: str
    part: str
    family: str
    units: dict[str, str]
    clock_period_ns: float
    layers: list[LayerEstimate]
    latency_cycles: int
    latency_us: float
    budget_us: float
    dsp: int
    lut: int
    ff: int
    bram: int
    lutram: int
    available: dict[str, int]
    share: dict[str, float]
    fits_latency: bool
    fits_resources: bool
    #: ops whose rules have no measured error (no public synthesis to compare with): the error
    #: bands of the fixed-point rules do not apply to them
    uncalibrated: list[str] = field(default_factory=list)
    #: what the backend does not build as the IR asks (its schedule's words): costed as built
    unbuilt: list[str] = field(default_factory=list)

    @property
    def fits(self) -> bool:
        return self.fits_latency and self.fits_resources

    @property
    def bram18k(self) -> int | None:
        return self.bram if self.units["bram"] == "BRAM18K" else None


#: Ops whose estimate has no measured error (verify and format_estimate say so instead of a band).
UNCALIBRATED = frozenset(op for op, rule in RULES.items() if rule.uncalibrated)
#: Why each uncalibrated item has no error band: an op, or the part's vendor.
#: (The rules are calibrated on public Vitis reports only: no public Intel Quartus or oneAPI hls4ml
#: synthesis report with figures was found.)
INTEL_PART = "Intel part"  #: the uncalibrated item an Intel part adds (no error bands at all)
UNCALIBRATED_WHY = {
    **{op: str(RULES[op].uncalibrated) for op in sorted(UNCALIBRATED)},
    INTEL_PART: "no public Intel synthesis report to calibrate on",
}


#: What format_estimate says under the table: the error row's meaning, or why an Intel part has none.
_BANDS_NOTE = (
    "Every figure above is an estimate. The error row is the estimator's measured |estimate / published",
    "- 1| on public hls4ml synthesis reports (tests/data/synthesis_reports.json: 9 GRU cells, 13 dense",
    "layers, estimated in its hls4ml layout; bench/results/estimate.md). No synthesis of spill-hls's own",
    "kernels is published, so the row covers the estimator's rules, not this kernel's structure.",
)
_INTEL_NOTE = (
    "Every figure above is an estimate by rules calibrated on public Vitis hls4ml synthesis reports",
    "(bench/results/estimate.md), applied to this Intel part's DSP blocks and M20K; not measured.",
)


def uncalibrated_text(items: list[str]) -> str:
    """`items` with the reason each has no error band: "observer (...); Intel part (...)"."""
    return "; ".join(f"{k} ({UNCALIBRATED_WHY[k]})" for k in items)


def _io_stage(c: Ctx) -> LayerEstimate:
    """e = s - 1 at the input and the saturating clamp of the action at the output."""
    e = c.ir.input_precision
    o = c.ir.output.precision
    path = CyclePath(c.usable)
    path.comb(t_add(e.width))
    path.comb(t_add(o.width))  # clamp: two compares in parallel, then a mux
    path.comb(T_MUX_NS)
    path.close()
    lut = e.width + 3 * o.width
    ff = o.width + (o.width if c.ir.output.feedback else 0)
    return LayerEstimate(
        "io",
        "io",
        0,
        0,
        lut,
        ff + e.width,
        0,
        0,
        path.total() + TOP_OVERHEAD_CYCLES,
        ["input e = s - 1, output clamp, handshake"],
    )


#: The estimator's layouts: spill-hls's own kernels (kernels.h), or hls4ml's (hls4ml.py).
LAYOUTS = ("spill-hls", "hls4ml")


def layer_estimates(ir: IR, layers: list[Op] | None = None) -> tuple[list[LayerEstimate], LayerEstimate]:
    """The estimate (spill-hls's kernels) of each of `layers` (default: all of `ir`'s) and of the
    input/output stage, on `ir`'s part and clock: what `estimate` sums, asked per layer by the
    reuse search of convert/reuse.py."""
    c = Ctx(ir, lookup_part(ir.target.part))
    chosen = list(ir.layers) if layers is None else layers
    return _spill_hls_layers(c, chosen), _io_stage(c)


def _spill_hls_layers(c: Ctx, layers: list[Op]) -> list[LayerEstimate]:
    """Each layer by its op's rule for spill-hls's kernel."""
    unknown = [ly.op for ly in layers if ly.op not in RULES]
    if unknown:
        raise SpillHlsError(f"estimate: no estimate for op {unknown[0]!r}")
    return [RULES[ly.op].estimate(c, ly) for ly in layers]


def _hls4ml_layers(c: Ctx, layers: list[Op], strategy: str) -> list[LayerEstimate]:
    """Each layer by its op's rule for hls4ml's kernel (dense and GRU: the ops hls4ml and the IR share)."""
    hls4ml.check_strategy(strategy)
    out = []
    for ly in layers:
        rule = RULES.get(ly.op)
        if rule is None or rule.hls4ml is None:
            raise SpillHlsError(
                f"estimate: the hls4ml layout has no kernel for the {ly.op} layer {ly.name!r}"
            )
        out.append(rule.hls4ml(c, ly, strategy))
    return out


def estimate(
    ir: IR,
    part: str | None = None,
    clock_period_ns: float | None = None,
    layout: str = "spill-hls",
    strategy: str = "Resource",
    clock_uncertainty: float | None = None,
    budget_us: float = BUDGET_US,
) -> Estimate:
    """Estimate cycles per tick and resources of `ir` on its target part (or `part`) and clock.

    layout "hls4ml" estimates the layers as hls4ml 1.0 would build them (its `strategy`, Vivado
    HLS's 12.5 % clock uncertainty unless `clock_uncertainty` says otherwise), without the top
    function's input/output stage: for comparing with an hls4ml design and its reports."""
    if layout not in LAYOUTS:
        raise SpillHlsError(f"estimate: layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    p = lookup_part(part if part is not None else ir.target.part)
    if clock_period_ns is not None and clock_period_ns != ir.target.clock_period_ns:
        from dataclasses import replace

        ir = replace(ir, target=replace(ir.target, clock_period_ns=float(clock_period_ns)))
    if layout == "hls4ml":
        unc = hls4ml.VIVADO_CLOCK_UNCERTAINTY if clock_uncertainty is None else clock_uncertainty
        c = Ctx(ir, p, unc)
        layers = _hls4ml_layers(c, list(ir.layers), strategy)
    else:
        c = Ctx(ir, p, CLOCK_UNCERTAINTY if clock_uncertainty is None else clock_uncertainty)
        layers = [*_spill_hls_layers(c, list(ir.layers)), _io_stage(c)]
    unbuilt = [] if layout == "hls4ml" else [n for ly in ir.layers for n in c.backend.schedule(ly).unbuilt]
    cycles = sum(ly.cycles for ly in layers)
    period = ir.target.clock_period_ns
    latency_us = cycles * period / 1000.0
    budget = float(budget_us)  # the loop's tick, never ir.json's
    totals = {k: sum(getattr(ly, k) for ly in layers) for k in ("dsp", "lut", "ff", "bram", "lutram")}
    fam = p.family
    lut_units = math.ceil(totals["lut"] / fam.luts_per_logic_unit)
    available = {"dsp": p.dsp, "lut": p.lut, "ff": p.ff, "bram": p.bram}
    used = {"dsp": totals["dsp"], "lut": lut_units, "ff": totals["ff"], "bram": totals["bram"]}
    share = {k: used[k] / available[k] for k in available}
    return Estimate(
        name=ir.name,
        part=p.name,
        family=fam.name,
        units={"dsp": fam.dsp_name, "lut": fam.lut_name, "bram": fam.bram_name},
        clock_period_ns=period,
        layers=layers,
        latency_cycles=cycles,
        latency_us=latency_us,
        budget_us=budget,
        dsp=used["dsp"],
        lut=used["lut"],
        ff=used["ff"],
        bram=used["bram"],
        lutram=math.ceil(totals["lutram"] / fam.luts_per_logic_unit),
        available=available,
        share=share,
        fits_latency=latency_us <= budget,
        fits_resources=all(v <= 1.0 for v in share.values()),
        uncalibrated=sorted({ly.op for ly in ir.layers if ly.op in UNCALIBRATED})
        + ([INTEL_PART] if fam.vendor == "intel" else []),
        unbuilt=unbuilt,
    )


def estimate_to_dict(est: Estimate) -> dict[str, Any]:
    """A JSON-ready dict: totals at the top level (verify's --json keys), layers below."""
    d = asdict(est)
    d["fits"] = est.fits
    d["bram18k"] = est.bram18k
    d["error_bands"] = {k: {"median": m, "worst": w, "reports": n} for k, (m, w, n) in ERROR_BANDS.items()}
    return d


def _row(cells: list[object]) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def format_estimate(est: Estimate) -> str:
    """A Markdown section: latency against the budget, then resources per layer and in total."""
    u = est.units
    ok = "fits" if est.fits_latency else "OVER BUDGET"
    lines = [
        f"Latency (estimate): {est.latency_cycles} cycles per tick at {est.clock_period_ns:g} ns = "
        f"{est.latency_us:.3f} us of the {est.budget_us:g} us budget ({ok}).",
        "",
        f"Resources on {est.part} ({est.family}; estimate, no vendor tool):",
        "",
        _row(
            [
                "layer",
                "op",
                "multipliers",
                u["dsp"],
                u["lut"],
                "FF",
                u["bram"],
                f"ROM in {u['lut']}",
                "cycles",
            ]
        ),
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for ly in est.layers:
        lines.append(
            _row([ly.name, ly.op, ly.multipliers, ly.dsp, ly.lut, ly.ff, ly.bram, ly.lutram, ly.cycles])
        )
    lines.append(
        _row(
            [
                "**total**",
                "",
                sum(ly.multipliers for ly in est.layers),
                f"**{est.dsp}**",
                f"**{est.lut}**",
                f"**{est.ff}**",
                f"**{est.bram}**",
                est.lutram,
                f"**{est.latency_cycles}**",
            ]
        )
    )
    sh = est.share
    lines.append(
        _row(
            [
                f"share of {est.part}",
                "",
                "",
                f"{100 * sh['dsp']:.1f} %",
                f"{100 * sh['lut']:.1f} %",
                f"{100 * sh['ff']:.1f} %",
                f"{100 * sh['bram']:.1f} %",
                "",
                "",
            ]
        )
    )

    def band(k: str) -> str:
        median, worst, _ = ERROR_BANDS[k]
        return f"{100 * median:.0f} % / {100 * worst:.0f} %"

    calibrated_part = INTEL_PART not in est.uncalibrated  # the bands are Vitis reports' only
    if calibrated_part:
        figures = [band(k) for k in ("dsp", "lut", "ff", "bram")]
        lines.append(_row(["error, median / worst", "", "", *figures, "", band("cycles")]))
    if est.uncalibrated:
        why = uncalibrated_text(est.uncalibrated)
        covered = "the error row does not cover it" if calibrated_part else "no error row"
        lines += ["", f"Not calibrated, so {covered}: {why}."]
    if est.unbuilt:
        lines += ["", "Not built as the IR asks (costed as built):", *(f"- {n}" for n in est.unbuilt)]
    lines += ["", *(_BANDS_NOTE if calibrated_part else _INTEL_NOTE)]
    if not est.fits_resources:
        over = ", ".join(k for k, v in sh.items() if v > 1.0)
        lines += ["", f"Does not fit {est.part}: {over} over 100 %."]
    return "\n".join(lines) + "\n"
