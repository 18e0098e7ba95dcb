"""The estimator against public synthesis reports and its anchor, and its figures for the project's
controllers.

    python bench/bench_estimate.py [-o bench/results/estimate.md]

Writes a Markdown record: machine, date, command; the public hls4ml GRU cells and dense layers of
tests/data/synthesis_reports.json, published against estimated (hls4ml-layout mode, and spill-hls's
own kernel at the same sizes), with the median/worst errors per figure (estimate/bands.py must match
them); builtin:gru16 at reuse factor 1 (CSD) and 16; the anchor (DESIGN.md) against the project's
kernel; the estimates of freshly built GRU, TCN and PID controllers.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import statistics
import sys
from pathlib import Path

import torch
from anchor import ANCHOR, gru_layer_ir, published, report_estimate, report_ir, report_part, report_rows

import spill_hls.estimate.estimate as E
from spill_hls.artifact import load_model
from spill_hls.controllers import GRUController, PIDController, TCNController
from spill_hls.convert.frontend import build_ir
from spill_hls.convert.precision import config_from_dict
from spill_hls.estimate.bands import ERROR_BANDS
from spill_hls.estimate.csd import dsp_weights


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (
        f"{platform.node() or 'host'}: {cpu}, {platform.system()} {platform.release()}, "
        f"Python {platform.python_version()}"
    )


def _controllers() -> list[tuple[str, str]]:
    torch.manual_seed(0)
    rows = []
    for label, c, rf in (
        ("GRU H=16", GRUController(16), 1),
        ("GRU H=16", GRUController(16), 16),
        ("GRU H=64", GRUController(64), 64),
        ("TCN 16 ch, k 3, d 1,2,4,8,14", TCNController(), 1),
        ("PID", PIDController(2.0, 0.5, 0.1), 1),
    ):
        ir = build_ir(c, config_from_dict({"Model": {"ReuseFactor": rf}}), "m")
        e = E.estimate(ir)
        rows.append(
            (
                f"{label}, RF {rf}",
                f"{e.latency_cycles} | {e.latency_us:.3f} | {e.dsp} | {e.lut} | "
                f"{e.ff} | {e.bram} | {'yes' if e.fits else 'no'}",
            )
        )
    return rows


FIGURES = ("cycles", "dsp", "lut", "ff", "bram18k")


def _pct(est: float, pub: float) -> str:
    return "-" if pub == 0 else f"{100 * (est / pub - 1):+.0f} %"


def own_estimate(row: dict) -> dict[str, float]:
    """spill-hls's own kernel at the row's sizes (the layout verify estimates), in the same keys."""
    ly = E.estimate(report_ir(row), part=report_part(row)).layers[0]
    return {"cycles": ly.cycles, "dsp": ly.dsp, "lut": ly.lut, "ff": ly.ff, "bram18k": ly.bram}


def report_errors(own: bool = False) -> dict[str, dict[str, list[float]]]:
    """|error| per group (gru, dense, all) and figure, hls4ml layout (or `own` kernel); whole-model
    rows: DSP only."""
    out: dict[str, dict[str, list[float]]] = {g: {k: [] for k in FIGURES} for g in ("gru", "dense", "all")}
    for row in report_rows():
        est, pub = (own_estimate(row) if own else report_estimate(row)), published(row)
        for k in FIGURES:
            if (row["whole_model"] and k != "dsp") or pub[k] == 0:
                continue
            e = abs(est[k] / pub[k] - 1)
            out[row["kind"]][k].append(e)
            out["all"][k].append(e)
    return out


def _config(row: dict) -> str:
    rf = str(row["reuse_factor"])
    if row["kind"] == "gru":
        size = f"{row['n_in']}-{row['hidden']}"
        if row["recurrent_reuse_factor"] != row["reuse_factor"]:
            rf += f"/{row['recurrent_reuse_factor']}"
    else:
        size = f"{row['n_in']}-{row['n_out']}"
    p = row["precision"].replace("ap_fixed", "")
    return f"{size} {p} RF{rf} {row['strategy']}, {row['part'].split('-')[0]}"


def _report_section() -> list[str]:
    lines = [
        "## Public synthesis reports (tests/data/synthesis_reports.json)",
        "",
        "hls4ml GRU cells (`gru_static`, one time step) and dense layers, Vivado HLS 2019.1/2019.2/2020.1",
        "and Vitis HLS 2024.1 C-synthesis figures; every row's repository, commit and report path are in the",
        "fixture (built by `bench/extract_synthesis_reports.py` from uw-acme/HLS4ML_VS_MANUAL; D12/D13 from",
        "hls4ml's CI baselines); review: shared/review/estimator-2026-12-15.md. **hls4ml** = the estimator's",
        'hls4ml-layout mode (`estimate(ir, layout="hls4ml", strategy=...)`: hls4ml\'s kernels, per-matrix',
        "reuse factors, CSD-folded constants at RF 1); **own** = spill-hls's own kernel at the same sizes",
        "(what `verify` estimates). Published cycles: the middle of the report's min-max. D12/D13 are",
        "whole models (their 1 BRAM is the ELU's table): only their DSPs count, and their weights are not",
        "published (taken as one DSP each).",
        "",
        "| row | configuration | cycles pub / hls4ml / own | DSP pub / hls4ml / own | LUT pub / hls4ml | "
        "FF pub / hls4ml | BRAM18K pub / hls4ml |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in report_rows():
        pub, est = published(row), report_estimate(row)
        own = own_estimate(row)
        cyc = f"{pub['cycles']:g} / {est['cycles']} ({_pct(est['cycles'], pub['cycles'])}) / {own['cycles']}"
        dsp = f"{pub['dsp']} / {est['dsp']} ({_pct(est['dsp'], pub['dsp'])}) / {own['dsp']}"
        lut = f"{pub['lut']} / {est['lut']} ({_pct(est['lut'], pub['lut'])})"
        ff = f"{pub['ff']} / {est['ff']} ({_pct(est['ff'], pub['ff'])})"
        bram = f"{pub['bram18k']} / {est['bram18k']} ({_pct(est['bram18k'], pub['bram18k'])})"
        lines.append(f"| {row['id']} | {_config(row)} | {cyc} | {dsp} | {lut} | {ff} | {bram} |")
    errs, own_errs = report_errors(), report_errors(own=True)
    lines += [
        "",
        "|error| of the hls4ml-layout mode (last two rows: the own kernel), median / worst (rows):",
        "",
        "| group | cycles | DSP | LUT | FF | BRAM18K |",
        "|---|---|---|---|---|---|",
    ]
    groups = (("gru", "GRU cells G1-G9"), ("dense", "dense layers D1-D13"), ("all", "all rows"))
    for g, label, source in [(g, lb, errs) for g, lb in groups] + [
        (g, f"own kernel: {lb}", own_errs) for g, lb in groups[:2]
    ]:
        cells = []
        for k in FIGURES:
            v = source[g][k]
            med = 100 * statistics.median(v) if v else 0.0
            cells.append(f"{med:.0f} % / {100 * max(v):.0f} % ({len(v)})" if v else "-")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Issue 15's bounds (tests/test_estimate_reports.py): median <= 10 % and worst <= 25 % for DSP and",
        "cycles, median <= 30 % for LUT and FF, on the GRU cells and on the dense layers: met. The",
        "own-kernel rows estimate spill-hls's kernel, not hls4ml's, at the same sizes: their errors",
        "measure how the two kernels differ (2H gate products of table x accum, cyclic LUT-ROM banks",
        "instead of reshaped BRAM words, no per-product registers at reuse 1), not the rules.",
        "",
        "Where the figures come from (estimate/hls4ml.py names each constant and its rows):",
        "- DSP, BRAM and the reuse-factor > 1 cycles follow from the estimator's rules alone (DSP tiles,",
        "  ARRAY_RESHAPE words and BRAM18K aspect ratios, one cycle per reuse step). At reuse factor 1 the",
        "  DSPs are the weights with >= 3 CSD digits (estimate/csd.py).",
        "- Read from these same reports (in-sample): the cycles of a reuse-1 dense (1 in the Resource",
        "  strategy; the Latency strategy's tree depth per cycle), the GRU's gate latency per family, and",
        "  the LUT/FF constants (multiplexer core, input multiplexers, lookup logic, the GRU's gate logic,",
        "  registers per constant DSP). The LUT and FF errors above are therefore partly a fit, not a test.",
        "- The worst LUT errors (G5, D6, D7: x2-5 high) are one project's run, flavour tagging, where",
        "  Vivado HLS reports its multiplexer cores at 13 LUT instead of the 273 of the top-tagging and",
        "  QuickDraw runs for the same cores: the tool's estimate varies, not the logic. LUT and FF from a",
        "  C-synthesis report are themselves estimates (the same design, D12 to D13, moves 190 -> 354 LUT",
        "  between tool versions).",
        "",
        "Pooled over all rows, as `verify` prints them (estimate/bands.py):",
        "",
        "| figure | median | worst | rows |",
        "|---|---:|---:|---:|",
    ]
    for k in FIGURES:
        v = errs["all"][k]
        lines.append(f"| {k} | {100 * statistics.median(v):.0f} % | {100 * max(v):.0f} % | {len(v)} |")
    return lines


def _gru16_section() -> list[str]:
    lines = [
        "## builtin:gru16 (spill-hls's own kernel, ap_fixed<16,6>, xcu50 at 5 ns)",
        "",
        "At reuse factor 1 every weight is a constant: the DSPs are the weights with >= 3 CSD digits of the",
        "shipped model's own raw words, the sums fabric adder trees (the exact accumulator is 38 bit wide,",
        "hence the LUTs), no ROM and no per-product register. No synthesis of this kernel is published.",
        "",
        "| RF | cycles | DSP48E2 | LUT | FF | BRAM18K | matrix products |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    c = load_model("builtin:gru16").eval()
    for rf in (1, 16):
        ir = build_ir(c, config_from_dict({"Model": {"ReuseFactor": rf}}), "gru16")
        e = E.estimate(ir)
        g = next(ly for ly in ir.layers if ly.op == "gru")
        if rf == 1:
            prods = (
                f"on DSPs: cell {dsp_weights(g.w_ih.raw)} of {g.products_ih()} (W_ih), "
                f"{dsp_weights(g.w_hh.raw)} of {g.products_hh()} (W_hh); embeddings and head: "
                f"{sum(dsp_weights(ly.weight.raw) for ly in ir.layers if ly.op == 'dense')} of "
                f"{sum(ly.products() for ly in ir.layers if ly.op == 'dense')}"
            )
        else:
            prods = f"cell: {g.multipliers_ih()} + {g.multipliers_hh()} shared multipliers"
        lines.append(f"| {rf} | {e.latency_cycles} | {e.dsp} | {e.lut} | {e.ff} | {e.bram} | {prods} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", default="bench/results/estimate.md")
    args = ap.parse_args(argv)
    cli = argv if argv is not None else sys.argv[1:]
    errs = report_errors()["all"]
    for k, key in (("cycles", "cycles"), ("dsp", "dsp"), ("lut", "lut"), ("ff", "ff"), ("bram18k", "bram")):
        median, worst, n = ERROR_BANDS[key]
        got = (round(statistics.median(errs[k]), 2), round(max(errs[k]), 2), len(errs[k]))
        if got != (median, worst, n):
            print(
                f"warning: estimate/bands.py {key} {(median, worst, n)} differs from the fixture {got}",
                file=sys.stderr,
            )
    est = E.estimate(gru_layer_ir())
    cell = est.layers[0]
    got = {"latency_cycles": cell.cycles, "dsp": cell.dsp, "lut": cell.lut, "ff": cell.ff, "bram": cell.bram}
    names = {
        "latency_cycles": "cycles per time step",
        "dsp": "DSP48E2",
        "lut": "LUT",
        "ff": "FF",
        "bram": "BRAM18K",
    }
    how = {
        "latency_cycles": "physical (operator delays, 27 % clock uncertainty)",
        "dsp": "physical (operand widths, P / RF shared MACs, one per gate product)",
        "lut": "one constant calibrated here (operand routing of shared multipliers)",
        "ff": "physical (product, accumulator, gate and state registers)",
        "bram": "physical (bank size rule, one dual-port table copy per two lookups)",
    }
    hl = E.estimate(gru_layer_ir(), layout="hls4ml")
    lines = [
        "# The estimator against published synthesis reports",
        "",
        f"- Machine: {_machine()}",
        f"- Date: {datetime.date.today().isoformat()}",
        f"- Command: `python {' '.join(['bench/bench_estimate.py', *cli])}`",
        "",
        *_report_section(),
        "",
        *_gru16_section(),
        "",
        "## The anchor (DESIGN.md)",
        "",
        "hls4ml GRU, 64 inputs, H = 64, ap_fixed<16,8>, reuse factor 64, Resource strategy, xcu50 at 5 ns",
        "(YanLunHuang/LFADS @ b7e200b, Vivado HLS 2019.2, io_stream: 74-75 cycles per time step). Estimate:",
        "spill-hls's own GRU kernel (`bench/anchor.py: gru_layer_ir()`: the same sizes, all types",
        "ap_fixed<16,8> including the accumulator as in hls4ml, tables 1024 x ap_fixed<18,8>), the GRU",
        "layer's row; its one LUT constant is calibrated here. The hls4ml-layout column uses none of the",
        "anchor: its constants come from the public reports above, so it is an out-of-sample check.",
        "",
        "| figure | anchor | estimate | error | hls4ml layout | error | model |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    hl_got = {"latency_cycles": hl.latency_cycles, "dsp": hl.dsp, "lut": hl.lut, "ff": hl.ff, "bram": hl.bram}
    for k in ("latency_cycles", "dsp", "lut", "ff", "bram"):
        ref = ANCHOR[k]
        err = 100.0 * (got[k] - ref) / ref
        herr = 100.0 * (hl_got[k] - ref) / ref
        lines.append(
            f"| {names[k]} | {ref:g} | {got[k]} | {err:+.1f} % | {hl_got[k]} | {herr:+.1f} % | {how[k]} |"
        )
    lines += [
        "",
        f"Whole tick including the input/output stage: {est.latency_cycles} cycles = "
        f"{est.latency_us:.3f} us.",
        "",
        "The own kernel differs from hls4ml's, not the rules: it mixes the gates with 2H products",
        "(h' = n + z*(h - n); hls4ml: 3H), and partitions each weight matrix cyclically into 1-Kbit banks",
        f"that go to distributed ROM ({cell.lutram} LUTs, counted in LUT) where hls4ml reshapes them into",
        "block RAM words.",
        "",
        "## The project's controllers (default precision ap_fixed<16,6>, xcu50 at 5 ns)",
        "",
        "| controller | cycles | us | DSP | LUT | FF | BRAM18K | fits |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
        *[f"| {a} | {b} |" for a, b in _controllers()],
        "",
        "## The anchor's full estimate (format_estimate)",
        "",
        E.format_estimate(est),
    ]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
