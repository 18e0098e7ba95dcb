"""Build tests/data/synthesis_reports.json: the public hls4ml synthesis reports the estimator is
checked against (../shared/review/estimator-2026-12-15.md lists every row and its source).

    python bench/extract_synthesis_reports.py MIRROR [-o tests/data/synthesis_reports.json]

MIRROR is a git clone of https://github.com/uw-acme/HLS4ML_VS_MANUAL (the commits below must be in
it). For each row it reads, with `git show COMMIT:PATH`, the module's Vivado HLS `*_csynth.rpt`
(latency min/max, BRAM_18K, DSP48E, FF, LUT of the `Total` row, the tool version, the device, the
clock uncertainty) and, for the reuse-factor-1 rows, the weights of `firmware/weights/*.h`,
quantised as the C++ literal becomes ap_fixed<W,I> (AP_TRN: floor(x * 2^F)). The configurations
(sizes, reuse factors, strategy, precision) are those of the commit's hls4ml_config.yml and
firmware/parameters.h, written out below. The two hls4ml CI rows (D12, D13) are copied from the
JSON baselines named in their `source`.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
from pathlib import Path

REPO = "uw-acme/HLS4ML_VS_MANUAL"
REPORT = "myproject_prj/solution1/syn/report"
TOPTAG = "documents/Benchmarks/RNN/toptagging/hls/toptagging_gru_hls4ml_prj"
TOPTAG_L = "documents/Benchmarks/Toptag/model_gru_hls/hls4ml_prj"
GRU1 = "documents/Benchmarks/GRU/model_1/hls4ml_prj"
FTAG = "documents/Benchmarks/RNN/ftag/hls/ftag_gru_hls4ml_prj"
QD = "documents/Benchmarks/RNN/quickdraw/hls/quickdraw_gru_hls4ml_prj"
QDS = "src/hdl/Quickdraw/keras/model_1/hls4ml_gru"
_L0 = "0_" * 33

# id, what, commit, folder, module report, kind, sizes, precision, reuse factors, strategy,
# io, weights (ih, hh) or (w,) for RF-1 rows
ROWS = [
    (
        "G1",
        "toptag GRU 6-20",
        "79a401e0",
        TOPTAG,
        "gru_static_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config2_s",
        "gru",
        (6, 20),
        "ap_fixed<16,6>",
        (30, 20),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "G2",
        "toptag GRU 6-20",
        "998be224",
        TOPTAG,
        "gru_static_ap_fixed_18_8_5_3_0_ap_fixed_18_8_5_3_0_config2_s",
        "gru",
        (6, 20),
        "ap_fixed<18,8>",
        (1, 1),
        "Resource",
        "io_parallel",
        ("w2", "wr2"),
    ),
    (
        "G3",
        "toptag GRU 6-20",
        "29b3c546",
        TOPTAG_L,
        "gru_static_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config2_false_s",
        "gru",
        (6, 20),
        "ap_fixed<16,6>",
        (1, 1),
        "Latency",
        "io_parallel",
        ("w2", "wr2"),
    ),
    (
        "G4",
        "GRU model_1 6-5",
        "be05b22f",
        GRU1,
        "gru_static_ap_fixed_18_8_5_3_0_ap_fixed_18_8_5_3_0_config2_s",
        "gru",
        (6, 5),
        "ap_fixed<18,8>",
        (1, 1),
        "Resource",
        "io_parallel",
        ("w2", "wr2"),
    ),
    (
        "G5",
        "ftag GRU 6-120",
        "79a401e0",
        FTAG,
        "gru_static_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config2_s",
        "gru",
        (6, 120),
        "ap_fixed<16,6>",
        (30, 30),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "G6",
        "quickdraw GRU 3-128",
        "79a401e0",
        QD,
        "gru_static_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config2_s",
        "gru",
        (3, 128),
        "ap_fixed<16,6>",
        (24, 32),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "G7",
        "quickdraw GRU 3-128",
        "a796c0a1",
        QD,
        "gru_static_ap_fixed_18_8_5_3_0_ap_fixed_18_8_5_3_0_config2_s",
        "gru",
        (3, 128),
        "ap_fixed<18,8>",
        (24, 32),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "G8",
        "quickdraw GRU 3-32",
        "223b8cea",
        f"{QDS}/name",
        "gru_static_ap_fixed_20_10_5_3_0_ap_fixed_20_10_5_3_0_config2_false_s",
        "gru",
        (3, 32),
        "ap_fixed<20,10>",
        (288, 3072),
        "Resource",
        "io_stream",
        None,
    ),
    (
        "G9",
        "quickdraw GRU 3-32",
        "d9b6ea1e",
        f"{QDS}/smaller_reuse",
        "gru_static_ap_fixed_20_10_5_3_0_ap_fixed_20_10_5_3_0_config2_false_s",
        "gru",
        (3, 32),
        "ap_fixed<20,10>",
        (144, 128),
        "Resource",
        "io_stream",
        None,
    ),
    (
        "D1",
        "toptag dense 20-64",
        "79a401e0",
        TOPTAG,
        "dense_resource_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config3_s",
        "dense",
        (20, 64),
        "ap_fixed<16,6>",
        (20,),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "D2",
        "toptag dense 64-1",
        "79a401e0",
        TOPTAG,
        "dense_resource_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config5_s",
        "dense",
        (64, 1),
        "ap_fixed<16,6>",
        (32,),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "D3",
        "toptag dense 20-64",
        "998be224",
        TOPTAG,
        "dense_resource_ap_fixed_18_8_5_3_0_ap_fixed_18_8_5_3_0_config3_s",
        "dense",
        (20, 64),
        "ap_fixed<18,8>",
        (1,),
        "Resource",
        "io_parallel",
        ("w3",),
    ),
    (
        "D4",
        "toptag dense 64-1",
        "998be224",
        TOPTAG,
        "dense_resource_ap_fixed_18_8_5_3_0_ap_fixed_18_8_5_3_0_config5_s",
        "dense",
        (64, 1),
        "ap_fixed<18,8>",
        (1,),
        "Resource",
        "io_parallel",
        ("w5",),
    ),
    (
        "D5",
        "GRU model_1 dense 5-5",
        "be05b22f",
        GRU1,
        "dense_resource_ap_fixed_18_8_5_3_0_ap_fixed_18_8_5_3_0_config3_s",
        "dense",
        (5, 5),
        "ap_fixed<18,8>",
        (1,),
        "Resource",
        "io_parallel",
        ("w3",),
    ),
    (
        "D6",
        "ftag dense 120-50",
        "79a401e0",
        FTAG,
        "dense_resource_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config3_s",
        "dense",
        (120, 50),
        "ap_fixed<16,6>",
        (30,),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "D7",
        "ftag dense 50-10",
        "79a401e0",
        FTAG,
        "dense_resource_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config5_s",
        "dense",
        (50, 10),
        "ap_fixed<16,6>",
        (25,),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "D8",
        "ftag dense 10-3",
        "79a401e0",
        FTAG,
        "dense_resource_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config7_s",
        "dense",
        (10, 3),
        "ap_fixed<16,6>",
        (30,),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "D9",
        "quickdraw dense 128-256",
        "79a401e0",
        QD,
        "dense_resource_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config3_s",
        "dense",
        (128, 256),
        "ap_fixed<16,6>",
        (32,),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "D10",
        "quickdraw dense 128-5",
        "79a401e0",
        QD,
        "dense_resource_ap_fixed_16_6_5_3_0_ap_fixed_16_6_5_3_0_config7_s",
        "dense",
        (128, 5),
        "ap_fixed<16,6>",
        (32,),
        "Resource",
        "io_parallel",
        None,
    ),
    (
        "D11",
        "toptag dense 20-64",
        "29b3c546",
        TOPTAG_L,
        f"dense_latency_{_L0}s",
        "dense",
        (20, 64),
        "ap_fixed<16,6>",
        (1,),
        "Latency",
        "io_parallel",
        ("w3",),
    ),
]

#: The module reports of the GRU cells' two dense calls (W_ih, W_hh) where the weights are constants.
MATRIX_MODULES = {
    "G2": (
        "dense_resource_ap_fixed_18_8_5_3_0_ap_fixed_18_8_5_3_0_config2_1_s",
        "dense_resource_ap_fixed_18_8_5_3_0_ap_fixed_18_8_5_3_0_config2_2_s",
    ),
    "G3": (f"dense_latency_{_L0}2", f"dense_latency_{_L0}1"),
    "G4": (
        "dense_resource_ap_fixed_18_8_5_3_0_ap_fixed_18_8_5_3_0_config2_1_s",
        "dense_resource_ap_fixed_18_8_5_3_0_ap_fixed_18_8_5_3_0_config2_2_s",
    ),
}


def _ci_row(
    rid: str, tool: str, uncertainty_ns: float, cycles: int, lut: int, ff: int, commit: str, path: str
) -> dict:
    """One of hls4ml's CI baselines of test_keras_api.py::test_dense (Dense 1 -> 2 + ELU, defaults)."""
    return {
        "id": rid,
        "what": "hls4ml CI dense 1-2 (+ELU), whole model",
        "kind": "dense",
        "n_in": 1,
        "n_out": 2,
        "precision": "ap_fixed<16,6>",
        "reuse_factor": 1,
        "strategy": "Latency",
        "io_type": "io_parallel",
        "part": "xcu250-figd2104-2L-e",
        "tool": tool,
        "clock_ns": 5.0,
        "uncertainty_ns": uncertainty_ns,
        "whole_model": True,
        "weights": None,
        "published": {
            "cycles_min": cycles,
            "cycles_max": cycles,
            "dsp": 2,
            "lut": lut,
            "ff": ff,
            "bram18k": 1,
        },
        "source": {"repo": "fastmachinelearning/hls4ml", "commit": commit, "path": path},
    }


_BASELINES = "test/pytest/baselines"
CI = [
    _ci_row(
        "D12",
        "Vivado HLS 2020.1",
        0.625,
        2,
        190,
        89,
        "912e6cc05d6d68c9d2e168eb4105a3163d9b6166",
        f"{_BASELINES}/Vivado/2020.1/test_keras_api_test_dense_io_parallel-Vivado.json",
    ),
    _ci_row(
        "D13",
        "Vitis HLS 2024.1",
        1.35,
        3,
        354,
        145,
        "d79ad7625d3707f5e72d294f3a6013282ed7de8c",
        f"{_BASELINES}/Vitis/2024.1/test_keras_api_test_dense_io_parallel-Vitis.json",
    ),
]


def _show(mirror: Path, commit: str, path: str) -> str:
    return subprocess.run(
        ["git", "-C", str(mirror), "show", f"{commit}:{path}"], capture_output=True, text=True, check=True
    ).stdout


def parse_report(text: str) -> dict:
    """The figures of one *_csynth.rpt: latency range, the Total utilisation row, tool, device, clock."""
    lat = re.search(r"\+ Latency.*?\n\s*\|\s*(\d+)\|\s*(\d+)\|", text, re.S)
    tot = re.search(r"\|Total\s*\|\s*(\d+)\|\s*(\d+)\|\s*(\d+)\|\s*(\d+)\|", text)
    clk = re.search(r"\|ap_clk\s*\|\s*([\d.]+)(?: ns)?\s*\|\s*([\d.]+)(?: ns)?\s*\|\s*([\d.]+)", text)
    ver = re.search(r"\* Version:\s*(\S+)", text)
    dev = re.search(r"\* Target device:\s*(\S+)", text)
    if not (lat and tot and clk and ver and dev):
        raise SystemExit("error: not a Vivado HLS csynth report")
    return {
        "cycles_min": int(lat[1]),
        "cycles_max": int(lat[2]),
        "bram18k": int(tot[1]),
        "dsp": int(tot[2]),
        "ff": int(tot[3]),
        "lut": int(tot[4]),
        "tool": f"Vivado HLS {ver[1]}",
        "part": dev[1],
        "clock_ns": float(clk[1]),
        "uncertainty_ns": float(clk[3]),
    }


def weights(text: str, precision: str) -> list[int]:
    """The raw words of an hls4ml weights/*.h array at `precision` (AP_TRN: floor)."""
    body = text.split("#else", 1)[1]
    values = [float(v) for v in re.search(r"=\s*\{([^}]*)\}", body)[1].split(",")]
    w, i = (int(x) for x in re.fullmatch(r"ap_fixed<(\d+),(\d+)>", precision).groups())
    return [math.floor(v * (1 << (w - i))) for v in values]


def build(mirror: Path) -> dict:
    rows = []
    for rid, what, commit, folder, module, kind, sizes, prec, rfs, strategy, io, wnames in ROWS:
        path = f"{folder}/{REPORT}/{module}_csynth.rpt"
        rep = parse_report(_show(mirror, commit, path))
        row = {"id": rid, "what": what, "kind": kind}
        if kind == "gru":
            row.update(n_in=sizes[0], hidden=sizes[1], reuse_factor=rfs[0], recurrent_reuse_factor=rfs[1])
        else:
            row.update(n_in=sizes[0], n_out=sizes[1], reuse_factor=rfs[0])
        row.update(
            precision=prec,
            strategy=strategy,
            io_type=io,
            part=rep["part"],
            tool=rep["tool"],
            clock_ns=rep["clock_ns"],
            uncertainty_ns=rep["uncertainty_ns"],
            whole_model=False,
        )
        row["weights"] = None
        if wnames:
            ws = [weights(_show(mirror, commit, f"{folder}/firmware/weights/{n}.h"), prec) for n in wnames]
            row["weights"] = dict(zip(("w_ih", "w_hh") if kind == "gru" else ("w",), ws, strict=True))
        row["published"] = {k: rep[k] for k in ("cycles_min", "cycles_max", "dsp", "lut", "ff", "bram18k")}
        if kind == "gru" and rid in MATRIX_MODULES:  # the two dense calls' own reports (reuse-1 rows)
            row["published_matrices"] = {}
            for name, mod in zip(("w_ih", "w_hh"), MATRIX_MODULES[rid], strict=True):
                mrep = parse_report(_show(mirror, commit, f"{folder}/{REPORT}/{mod}_csynth.rpt"))
                row["published_matrices"][name] = {k: mrep[k] for k in ("cycles_max", "dsp", "lut", "ff")}
        full = subprocess.run(
            ["git", "-C", str(mirror), "rev-parse", commit], capture_output=True, text=True, check=True
        ).stdout.strip()
        row["source"] = {"repo": REPO, "commit": full, "path": path}
        rows.append(row)
    return {
        "about": "Public Vivado/Vitis HLS C-synthesis figures of hls4ml GRU cells "
        "(gru_static: one time step) "
        "and dense layers; configurations from each commit's hls4ml_config.yml and parameters.h; "
        "weights (reuse factor 1 rows) as raw ap_fixed words (AP_TRN). Built by "
        "bench/extract_synthesis_reports.py; review: shared/review/estimator-2026-12-15.md.",
        "rows": rows + CI,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mirror", type=Path, help="a git clone of uw-acme/HLS4ML_VS_MANUAL")
    ap.add_argument("-o", "--out", default="tests/data/synthesis_reports.json")
    args = ap.parse_args(argv)
    if not (args.mirror / "HEAD").exists() and not (args.mirror / ".git").exists():
        print(f"error: {args.mirror} is not a git repository", file=sys.stderr)
        return 2
    data = build(args.mirror)
    text = json.dumps(data, indent=1)
    # one line per weight array keeps the file readable
    text = re.sub(
        r"\[\s*(-?\d+(?:,\s*-?\d+)*)\s*\]",
        lambda m: "[" + ",".join(m[1].split()).replace(",,", ",") + "]",
        text,
    )
    Path(args.out).write_text(text + "\n")
    print(f"{args.out}: {len(data['rows'])} rows")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
