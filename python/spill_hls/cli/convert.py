"""`spill-hls convert MODEL -o DIR`: render an HLS project (firmware, testbench, csim, and a Vitis
script or, with --backend oneapi, a SYCL kernel and Intel CMake targets)."""

from __future__ import annotations

import argparse
import sys
from typing import Any


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("convert", help="convert a model.pt into an HLS project", description=__doc__)
    p.add_argument(
        "model", nargs="?", default=None, help="model file or builtin:NAME (spill-hls models lists them)"
    )
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="project folder to write")
    p.add_argument(
        "--config",
        metavar="YAML",
        help="hls4ml-shaped precision/reuse configuration (default: the NAME.hls.yaml beside the "
        "model if it ships one, else the defaults)",
    )
    p.add_argument(
        "--precision",
        metavar="TYPE",
        help='default precision, e.g. "ap_fixed<16,6,AP_RND,AP_SAT>" '
        '(or "ac_fixed<16,6,true,AC_RND,AC_SAT>" with --backend oneapi)',
    )
    p.add_argument(
        "--reuse-factor",
        type=_reuse_arg,
        metavar="N|auto",
        help="reuse factor of every layer; auto (the default): per layer, the fewest DSPs whose "
        "estimated latency meets --latency-target-us",
    )
    p.add_argument(
        "--latency-target-us",
        type=float,
        metavar="US",
        help="auto's latency target (default 10 %% of the 100 us tick; a float observer adds its own)",
    )
    p.add_argument(
        "--recurrent-reuse-factor",
        type=int,
        metavar="N",
        help="reuse factor of a GRU's recurrent matrix W_hh (default: its --reuse-factor)",
    )
    p.add_argument(
        "--backend",
        metavar="NAME",
        help="vitis (the default: ap_fixed, Vitis HLS), oneapi (ac_fixed, Intel oneAPI FPGA flow) or rtl "
        '(Verilog through da4ml; pip install "spill-hls[rtl]")',
    )
    p.add_argument(
        "--part", help="FPGA part (default xcu50-fsvh2104-2-e for vitis, 10AS066N3F40E2SG for oneapi)"
    )
    p.add_argument("--clock-period", type=float, metavar="NS", help="clock period in ns")
    p.add_argument("--table-size", type=int, metavar="N", help="entries of the sigmoid and tanh tables")
    p.add_argument(
        "--max-latency",
        type=int,
        default=4,
        metavar="N",
        help="an observer's deepest run-time latency (its queue's depth; default 4)",
    )
    p.add_argument(
        "--max-extra-lines",
        type=int,
        default=2,
        metavar="K",
        help="an observer's line slots beyond its harmonics, for ripple lines loaded at run time (default 2)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace the project in the output folder (files convert did not write are kept)",
    )
    p.set_defaults(run=run)


def _reuse_arg(v: str) -> int | str:
    if v == "auto":
        return v
    try:
        return int(v)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer or 'auto', got {v!r}") from None


def _run_time_sizes(max_latency: int, max_extra_lines: int) -> tuple[int, int]:
    """--max-latency and --max-extra-lines, checked (the kernel's bounds)."""
    from spill_hls.errors import SpillHlsError
    from spill_hls.sim.config import MAX_EXTRA_LINES

    if not 1 <= max_latency <= 64:
        raise SpillHlsError(f"--max-latency must be in [1, 64], got {max_latency}")
    if not 0 <= max_extra_lines <= MAX_EXTRA_LINES:
        raise SpillHlsError(f"--max-extra-lines must be in [0, {MAX_EXTRA_LINES}], got {max_extra_lines}")
    return max_latency, max_extra_lines


def _print_run_time_constants(ir: Any) -> None:
    """An observer's run-time constants block: its size and what it leaves free."""
    from spill_hls.hls.constants import constants_op

    op = constants_op(ir)
    if op is None:
        return
    used = sum(1 for f in op.nu[: op.lines] if f != 0.0)
    print(
        f"  run-time constants: {op.constants_words():,} words, latency {op.latency} of at most "
        f"{op.latency_max}, {used} of {op.lines} line slots (spill-hls constants writes another machine's)"
    )


def run(args: argparse.Namespace) -> int:
    from spill_hls.convert.api import DEFAULT_MODEL, convert, model_hls_config
    from spill_hls.convert.precision import apply_overrides, load_config
    from spill_hls.errors import SpillHlsError
    from spill_hls.estimate.estimate import estimate
    from spill_hls.untrusted import display

    if args.model is None:  # (a forgotten model once converted builtin:gru16 without a word)
        raise SpillHlsError(
            f"convert needs the model to convert: a model.pt or builtin:NAME (spill-hls models lists "
            f"them), e.g. spill-hls convert {DEFAULT_MODEL} -o {args.output}"
        )
    side = None if args.config is not None else model_hls_config(args.model)
    cfg = apply_overrides(
        load_config(args.config or side),
        args.precision,
        args.reuse_factor,
        args.table_size,
        args.part,
        args.clock_period,
        args.recurrent_reuse_factor,
        args.latency_target_us,
        args.backend,
    )
    cfg.max_latency, cfg.max_extra_lines = _run_time_sizes(args.max_latency, args.max_extra_lines)
    ir = convert(args.model, args.output, cfg, force=args.force)
    for w in ir.warnings:
        sys.stderr.write(f"warning: {display(w)}\n")
    n_const = sum(ly.constant_count() for ly in ir.layers)
    print(
        f"converted {display(args.model)} ({ir.kind.upper()}, {len(ir.layers)} layers, {n_const} constants) "
        f"-> {display(args.output)}"
    )
    for ly in ir.layers:
        res = ir.tensor(ly.output)
        print(
            f"  {ly.name:<13} {ly.op:<14} -> {res.name}[{res.size}] {res.precision}  {ly.datapath_text()}  "
            f"reuse {ly.reuse_text()}"
        )
    _print_run_time_constants(ir)
    for tb in ir.tables:
        print(
            f"  table {tb.function:<7} {tb.size} entries over [-{tb.range:g}, {tb.range:g}), "
            f"{tb.indexing} indexing, {tb.values.precision}"
        )
    auto = ir.source.get("reuse")
    if isinstance(auto, dict) and auto.get("auto"):
        print(
            f"  reuse auto: {auto['dsp']} DSPs, {auto['latency_us']:.2f} us estimated "
            + (
                f"within the {auto['latency_target_us']:g} us target"
                if auto["latency_us"] <= auto["latency_target_us"]
                else f"(the fastest design; the {auto['latency_target_us']:g} us target is not met)"
            )
            + " (--reuse-factor N or --latency-target-us to change)"
        )
    for note in estimate(ir).unbuilt:  # what the backend's schedule does not build as asked
        print(f"  not built as asked (estimated as built): {note}")
    if side is not None:
        print(f"  config {side.name} (shipped with the model; --config to use another)")
    out = ir.output.precision
    print(
        f"  output {out}, clipped to +-{ir.output.bound_raw * out.lsb:g} A; "
        f"part {ir.target.part} at {ir.target.clock_period_ns:g} ns"
    )
    if ir.target.backend == "rtl":  # no csim: Verilator's simulation and yosys, in verify
        print(f"simulate and synthesise: spill-hls verify {args.output}")
        return 0
    out_dir = display(args.output)
    print(
        f"build the csim: cmake -S {out_dir} -B {out_dir}/build && cmake --build {out_dir}/build "
        f"&& ctest --test-dir {out_dir}/build"
    )
    return 0
