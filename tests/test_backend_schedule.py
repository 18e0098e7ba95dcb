"""Each backend builds what the estimator costs: for every op x backend, the unroll factors and
multipliers of the backend's schedule are in the generated parameters.h, the op's kernel reads
them, and the estimate costs the same multipliers (or says what is not built)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from spill_hls.convert.api import model_hls_config
from spill_hls.convert.frontend import build_ir, load_for_convert
from spill_hls.convert.precision import HLSConfig, apply_overrides, config_from_dict, load_config
from spill_hls.estimate.estimate import estimate, format_estimate, layer_estimates
from spill_hls.hls.backends import BACKEND_UNITS as ALL_UNITS
from spill_hls.hls.render import render_project
from spill_hls.ir import IR
from spill_hls.ir.ops import OPS, Op
from spill_hls.ir.ops.gru import GRU
from spill_hls.targets.parts import checked_part_name

#: Models that hold every op of the IR between them (checked by the first test).
MODELS = ("builtin:gru16", "builtin:tcn16", "builtin:pid", "builtin:observer")
EXTRA = {"spills": 1, "steps": 1, "tolerance": 0.1, "bound_kind": "-", "loop": "open-loop", "seeds": "0..0"}

#: The backends that render C++ (the rtl backend writes Verilog: tests/test_rtl.py).
BACKEND_UNITS = {k: b for k, b in ALL_UNITS.items() if b.generate is None}


def _ir(model: str, backend: str, reuse: int | str, config: HLSConfig | None = None) -> IR:
    side = model_hls_config(model)
    cfg = config or (load_config(side) if side is not None else HLSConfig())
    cfg = apply_overrides(cfg, backend=backend, reuse_factor=reuse)
    cfg.part = checked_part_name(cfg.part_name)
    controller, source, name = load_for_convert(model)
    return build_ir(controller, cfg, name, source)


@pytest.fixture(scope="module")
def irs() -> dict[tuple[str, str], tuple[IR, dict[str, str]]]:
    """Every model on every backend at reuse factor 8 (most products shared: issue > 1), and the
    TCN at 512 (2 multipliers asked of 3-tap loops: oneAPI builds 1), rendered."""
    out = {}
    for m, reuse in [*((m, 8) for m in MODELS), ("builtin:tcn16", 512)]:
        for b in BACKEND_UNITS:
            ir = _ir(m, b, reuse)
            out[m, b, reuse] = (ir, render_project(ir, EXTRA))
    return out


def _cfg(parameters: str, layer: str) -> dict[str, int]:
    """The integer constants of `layer`'s config struct in a rendered parameters.h."""
    body = re.search(rf"struct {layer}_cfg \{{(.*?)\n\}};", parameters, re.S)
    assert body, f"no {layer}_cfg in parameters.h"
    return {k: int(v) for k, v in re.findall(r"static const int (\w+) = (\d+);", body.group(1))}


def _kernel(files: dict[str, str], op: str) -> str:
    """The text of `op`'s kernel: its function in kernels.h (and spill_observer.h for the observer)."""
    kernels = files["firmware/kernels.h"]
    start = kernels.index(f"void {op}(")
    text = kernels[start : kernels.index("\n}\n", start)]
    return text + files["firmware/spill_observer.h"] if op == "observer" else text


#: The Vitis config members that set each op's multipliers (ARRAY_PARTITION / ALLOCATION factors).
VITIS_MULTIPLIERS = {
    "dense": ("multipliers",),
    "conv1d_stream": ("multipliers",),
    "gru": ("multipliers_ih", "multipliers_hh"),
    "observer": ("lanes",),
}


def _oneapi_multipliers(op: str, f: dict[str, int]) -> tuple[int, ...]:
    """The multipliers oneAPI's unroll factors build: the product of a product loop nest's factors."""
    if op == "dense":
        return (f["unroll_out"] * f["unroll_in"],)
    if op == "conv1d_stream":
        return (f["unroll_out"] * f["unroll_in"] * f["unroll_tap"],)
    if op == "gru":
        return (f["unroll_gate"] * f["unroll_ih"], f["unroll_gate"] * f["unroll_hh"])
    return (f["lanes"],) if op == "observer" else ()


Rendered = dict[tuple[str, str, int], tuple[IR, dict[str, str]]]


def _asked(ly: Op) -> tuple[int, ...]:
    """The multipliers the IR's reuse factor asks of an op (products / reuse factor)."""
    return (ly.multipliers_ih(), ly.multipliers_hh()) if isinstance(ly, GRU) else (ly.multipliers(),)


def _layers(irs: Rendered, op: str, backend: str) -> list[tuple[IR, dict[str, str], Op]]:
    return [
        (ir, f, ly) for (_, b, _), (ir, f) in irs.items() if b == backend for ly in ir.layers if ly.op == op
    ]


def test_the_models_hold_every_op(irs: Rendered) -> None:
    assert {ly.op for ir, _ in irs.values() for ly in ir.layers} == set(OPS)


@pytest.mark.parametrize("backend", sorted(BACKEND_UNITS))
@pytest.mark.parametrize("op", sorted(OPS))
def test_the_costed_schedule_is_in_the_generated_code(irs: Rendered, op: str, backend: str) -> None:
    unit = BACKEND_UNITS[backend]
    found = _layers(irs, op, backend)
    assert found, f"no {op} layer in {MODELS}"
    for ir, files, ly in found:
        cfg = _cfg(files["firmware/parameters.h"], ly.name)
        sched = unit.schedule(ly)
        kernel = _kernel(files, op)
        for u in sched.unrolls:
            assert cfg[u.name] == u.factor, (ly, u)
            assert re.search(rf"SPILL_UNROLL\((CFG|C)::{u.name}\)", kernel), (
                f"{op} kernel never reads {u.name}"
            )
        # every factor the kernel reads comes from the schedule
        read = set(re.findall(r"SPILL_UNROLL\((?:CFG|C)::(\w+)\)", kernel))
        assert read == {u.name for u in sched.unrolls}
        # the multipliers the generated code asks for are the ones the estimate costs
        f = {u.name: u.factor for u in sched.unrolls}
        if backend == "oneapi":
            built = _oneapi_multipliers(op, f)
        else:  # Vitis: the partition factors (and ALLOCATION limits) of kernels.h, or the lanes
            built = tuple(cfg[k] for k in VITIS_MULTIPLIERS.get(op, ()))
            assert ("PIPELINE II = CFG::reuse_factor" in kernel) == (op != "observer")
        assert built == sched.multipliers
        (est,), _ = layer_estimates(ir, [ly])
        if op == "observer":
            assert est.multipliers == built[0]
        for m, label in zip(
            built, ("W_ih x", "W_hh h") if op == "gru" else (ly.name,)[: len(built)], strict=True
        ):
            costed = [n for n in est.notes if n.startswith(f"{label}: ") and " products on " in n]
            assert all(f" on {m} multipliers " in n for n in costed), (costed, m)
        if backend == "oneapi" and sched.multipliers and sched.multipliers != _asked(ly):
            assert sched.unbuilt and set(sched.unbuilt) <= set(estimate(ir).unbuilt)


def test_the_oneapi_gru16_loops_differ_between_auto_and_reuse_1() -> None:
    loops = {}
    for reuse in ("auto", 1):
        ir = _ir("builtin:gru16", "oneapi", reuse)
        files = render_project(ir, EXTRA)
        cell = next(ly for ly in ir.layers if ly.op == "gru")
        cfg = _cfg(files["firmware/parameters.h"], cell.name)
        loops[reuse] = {k: cfg[k] for k in ("unroll_gate", "unroll_ih", "unroll_hh")}
        assert re.search(
            r"SPILL_UNROLL\(CFG::unroll_hh\)\n\s*for \(int j = 0; j < CFG::n_hid", files["firmware/kernels.h"]
        )
    assert loops["auto"] != loops[1]
    assert loops[1] == {"unroll_gate": 48, "unroll_ih": cell.n_in, "unroll_hh": 16}  # every product at once


@pytest.mark.parametrize("backend", sorted(BACKEND_UNITS))
def test_the_observer_lanes_change_its_generated_code(backend: str) -> None:
    texts = {}
    for reuse in (2000, 8000):
        cfg = config_from_dict({"LayerName": {"observer": {"ReuseFactor": reuse}}})
        ir = _ir("builtin:observer", backend, reuse, cfg)
        files = render_project(ir, EXTRA)
        lanes = _cfg(files["firmware/parameters.h"], "observer")["lanes"]
        assert lanes == ir.layers[0].multipliers()
        assert layer_estimates(ir)[0][0].multipliers == lanes
        texts[reuse] = files["firmware/parameters.h"]
    assert texts[2000] != texts[8000]
    kernels = render_project(ir, EXTRA)["firmware/kernels.h"]
    assert (
        "instances = fmul limit = CFG::lanes" in kernels and "instances = fadd limit = CFG::lanes" in kernels
    )


def test_a_reuse_factor_oneapi_cannot_build_is_marked_in_the_estimate() -> None:
    pid_oneapi, pid_vitis = _ir("builtin:pid", "oneapi", 8), _ir("builtin:pid", "vitis", 8)
    marked = estimate(pid_oneapi)
    assert marked.unbuilt and "reuse factor 8 not built" in marked.unbuilt[0]
    assert "Not built as the IR asks" in format_estimate(marked)
    assert estimate(pid_vitis).unbuilt == [] and estimate(_ir("builtin:pid", "oneapi", 1)).unbuilt == []


@pytest.mark.skipif(shutil.which("clang++") is None, reason="needs clang++ (it reads #pragma unroll)")
def test_clang_builds_the_oneapi_unroll_factors(tmp_path: Path) -> None:
    """The device pass's pragmas as a compiler reads them: clang turns each `#pragma unroll n` of the
    oneAPI project into loop metadata; each layer's kernel carries its schedule's factors."""
    from spill_hls.hls.paths import include_dir

    ir = _ir("builtin:tcn16", "oneapi", 8)
    files = render_project(ir, EXTRA)
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    inc = include_dir()
    cmd = ["clang++", "-std=c++20", "-D__SYCL_DEVICE_ONLY__", "-S", "-emit-llvm", "-O0", "-o", "-"]
    cmd += [f"-I{inc / 'ac_types'}", f"-I{inc / 'fixed'}", f"-I{tmp_path / 'firmware'}"]
    ll = subprocess.run(
        [*cmd, str(tmp_path / "firmware/controller.cpp")], capture_output=True, text=True, check=True
    ).stdout
    counts = {
        k: int(v) for k, v in re.findall(r'^!(\d+) = !\{!"llvm.loop.unroll.count", i32 (\d+)\}', ll, re.M)
    }
    loops = dict(re.findall(r"^!(\d+) = distinct !\{!\d+, (.*)\}$", ll, re.M))
    for ly in ir.layers:
        body = re.search(
            rf"^define [^\n]*{len(ly.name) + 4}{ly.name}_cfg[^\n]*\{{\n(.*?)\n\}}", ll, re.M | re.S
        )
        assert body, ly.name
        factors = set()
        for ref in re.findall(r"!llvm.loop !(\d+)", body.group(1)):
            factors |= {counts[m] for m in re.findall(r"!(\d+)", loops[ref]) if m in counts}
        want = {u.factor for u in BACKEND_UNITS["oneapi"].schedule(ly).unrolls}
        assert factors == want, (ly.name, factors, want)
