"""The estimator against its public anchor (DESIGN.md), and its figures for the project's controllers.

    python bench/estimate_anchor.py [-o bench/results/estimate.md]

Writes a Markdown record: machine, date, command; the anchor (hls4ml GRU, 64 inputs, H = 64,
ap_fixed<16,8>, RF 64, xcu50 at 5 ns) against spill-hls's estimate of its own GRU kernel at the
same sizes and types, with the error; the estimator's rules applied to hls4ml's own layout
(3H Hadamard products, weights reshaped into RF-deep words) as a check of the rules themselves;
and the estimates of freshly built GRU, TCN and PID controllers.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import sys
from pathlib import Path

import torch
from anchor import ANCHOR, gru_layer_ir  # bench/anchor.py

import spill_hls.estimate.estimate as E
from spill_hls.controllers import GRUController, PIDController, TCNController
from spill_hls.convert.frontend import build_ir
from spill_hls.convert.precision import config_from_dict
from spill_hls.estimate.parts import ULTRASCALE_PLUS


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{platform.node() or 'host'}: {cpu}, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}")


def _hls4ml_layout_check() -> dict[str, int]:
    """The estimator's DSP and memory rules on hls4ml's GRU layout (not ours): 576 DSP, 268 BRAM18K."""
    h, n_in, rf, w = 64, 64, 64, 16
    block = 3 * h * n_in // rf                      # hls4ml's block_factor: multipliers per matrix
    dsp_mac = 2 * block * int(E.mult_cost(w, w, ULTRASCALE_PLUS)[0])
    dsp_hadamard = 3 * h * int(E.mult_cost(w, w, ULTRASCALE_PLUS)[0])  # r*h~, (1-z)*n, z*h
    bram_w = 2 * E.bram_blocks(rf, block * w, ULTRASCALE_PLUS)          # ARRAY_RESHAPE: rf x (block*16) bit
    bram_t = (2 * h // 2 + h // 2) * E.bram_blocks(1024, 18, ULTRASCALE_PLUS)
    return {"dsp": dsp_mac + dsp_hadamard, "bram": bram_w + bram_t}


def _controllers() -> list[tuple[str, str]]:
    torch.manual_seed(0)
    rows = []
    for label, c, rf in (("GRU H=16", GRUController(16), 1), ("GRU H=16", GRUController(16), 16),
                         ("GRU H=64", GRUController(64), 64),
                         ("TCN 16 ch, k 3, d 1,2,4,8,14", TCNController(), 1),
                         ("PID", PIDController(2.0, 0.5, 0.1), 1)):
        ir = build_ir(c, config_from_dict({"Model": {"ReuseFactor": rf}}), "m")
        e = E.estimate(ir)
        rows.append((f"{label}, RF {rf}", f"{e.latency_cycles} | {e.latency_us:.3f} | {e.dsp} | {e.lut} | "
                     f"{e.ff} | {e.bram} | {'yes' if e.fits else 'no'}"))
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", default="bench/results/estimate.md")
    args = ap.parse_args(argv)
    cli = argv if argv is not None else sys.argv[1:]
    est = E.estimate(gru_layer_ir())
    cell = est.layers[0]
    got = {"latency_cycles": cell.cycles, "dsp": cell.dsp, "lut": cell.lut, "ff": cell.ff, "bram": cell.bram}
    names = {"latency_cycles": "cycles per time step", "dsp": "DSP48E2", "lut": "LUT", "ff": "FF",
             "bram": "BRAM18K"}
    how = {"latency_cycles": "physical (operator delays, 27 % clock uncertainty)",
           "dsp": "physical (operand widths, P / RF shared MACs, one per gate product)",
           "lut": "one constant calibrated here (operand routing of shared multipliers)",
           "ff": "physical (product, accumulator, gate and state registers)",
           "bram": "physical (bank size rule, one dual-port table copy per two lookups)"}
    check = _hls4ml_layout_check()
    lines = [
        "# Estimator calibration against the public anchor",
        "",
        f"- Machine: {_machine()}",
        f"- Date: {datetime.date.today().isoformat()}",
        f"- Command: `python {' '.join(['bench/estimate_anchor.py', *cli])}`",
        "",
        "Anchor (DESIGN.md): hls4ml GRU, 64 inputs, H = 64, ap_fixed<16,8>, reuse factor 64, Resource",
        "strategy, xcu50 at 5 ns, Vitis HLS estimate. Estimate: spill-hls's own GRU kernel",
        "(`bench/anchor.py: gru_layer_ir()`: the same sizes, all types ap_fixed<16,8> including",
        "the accumulator as in hls4ml, tables 1024 x ap_fixed<18,8>), the GRU layer's row.",
        "",
        "| figure | anchor | estimate | error | model |",
        "|---|---:|---:|---:|---|",
    ]
    for k in ("latency_cycles", "dsp", "lut", "ff", "bram"):
        ref = ANCHOR[k]
        err = 100.0 * (got[k] - ref) / ref
        lines.append(f"| {names[k]} | {ref:g} | {got[k]} | {err:+.1f} % | {how[k]} |")
    lines += [
        "",
        f"Whole tick including the input/output stage: {est.latency_cycles} cycles = "
        f"{est.latency_us:.3f} us.",
        "",
        "Why DSP and BRAM differ: the kernels differ, not the rules.",
        "- DSP: hls4ml mixes the gates with 3H products (r*h~, (1-z)*n, z*h); spill-hls's kernel uses",
        "  h' = n + z*(h - n), 2H products: 384 + 128 = 512 instead of 384 + 192 = 576.",
        "- BRAM: hls4ml reshapes each weight matrix into 64-deep words of 192 x 16 bit (86 BRAM18K each);",
        "  spill-hls's kernel partitions it cyclically into 192 banks of 64 x 16 bit = 1 Kbit, which the",
        f"  estimator puts in distributed ROM ({cell.lutram} LUTs, counted in LUT), so only the 96 table",
        "  copies are block RAM in both designs.",
        "",
        "The same rules applied to hls4ml's layout:",
        "",
        "| figure | anchor | rules on hls4ml's layout | error |",
        "|---|---:|---:|---:|",
        f"| DSP48E2 | 576 | {check['dsp']} | {100.0 * (check['dsp'] - 576) / 576:+.1f} % |",
        f"| BRAM18K | 268 | {check['bram']} | {100.0 * (check['bram'] - 268) / 268:+.1f} % |",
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
