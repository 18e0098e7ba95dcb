"""The RTL in the closed loop's vectors: Verilator builds the project's top and testbench (in a
private temporary folder, from a copy of the project's rtl/ and tb/), the testbench runs the
intensity samples the emulator saw, tick by tick, and its raw action words are compared with the
emulator's as the csim's are (verify/csim.py's `compare`)."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spill_hls.errors import SpillHlsError
from spill_hls.hls.backends.rtl.project import META, RTL_DIR, TOP
from spill_hls.hls.backends.rtl.tools import executable, require
from spill_hls.ir.precision import Precision
from spill_hls.verify.csim import BUILD_TIMEOUT_S, BitAccuracy, _run, compare, run_timeout


@dataclass
class RTLRun:
    """What the simulation gave: the raw words, the measured latency and the wall times."""

    raw: np.ndarray  #: (spills, ticks)
    latency_cycles: int  #: the most cycles from a start edge to valid
    build_s: float
    run_s: float


def meta(project: Path) -> dict:
    path = project / META
    if not path.is_file():
        raise SpillHlsError(f"{project}: no {META} (not a project of convert --backend rtl)")
    return json.loads(path.read_text(encoding="utf-8"))


def _stage(project: Path, dest: Path) -> None:
    for sub in (RTL_DIR, "tb"):
        src = project / sub
        if src.is_symlink() or not src.is_dir():
            raise SpillHlsError(f"{src}: missing or a link; convert the model again")
        shutil.copytree(src, dest / sub, symlinks=False)


def build(project: Path, root: Path) -> tuple[Path, float]:
    """Verilator's testbench of `project`, built under `root`; (the executable, seconds)."""
    require("verilator")
    m = meta(project)
    _stage(project, root)
    src = root / RTL_DIR / "src"
    files = [
        src / f"{TOP}.v",
        *sorted((src / "static").glob("*.v")),
        *sorted(p for p in src.glob("*.v") if p.stem != TOP),
    ]
    cmd = [
        executable("verilator-cli"),
        "--cc",
        "--exe",
        "--build",
        "-O3",
        "-Wno-fatal",
        "-Wno-lint",
        "-Wno-style",
        "--top-module",
        m["top"],
        "--prefix",
        "Vtop",
        "-Mdir",
        str(root / "obj"),
        "-CFLAGS",
        f"-O1 -DIN_W={int(m['input_width'])} -DOUT_W={int(m['output_width'])}",
        "-j",
        str(max(1, min(4, os.cpu_count() or 1))),
        # the wheel's verilated.mk leaves the precompiled header's -include flag empty, which
        # breaks the build of a design large enough to be split into several files
        "-MAKEFLAGS",
        "CFG_CXXFLAGS_PCH_I=-include",
        "-o",
        "tb_rtl",
        *(str(f) for f in files),
        str(root / "tb" / "tb_rtl.cpp"),
    ]
    t0 = time.perf_counter()
    _run(cmd, BUILD_TIMEOUT_S, "Verilator build", "verilate and compile")
    exe = root / "obj" / "tb_rtl"
    if not exe.is_file():
        raise SpillHlsError(f"the Verilator build of {project} produced no testbench")
    return exe, time.perf_counter() - t0


def input_words(project: Path, intensity: np.ndarray) -> np.ndarray:
    """The raw words of the samples in the design's input precision (the one core's cast, as the
    emulator's input stage: convert/IR.md section 3)."""
    from spill_hls.ir import load_ir

    p = Precision.parse(load_ir(project).input_precision)
    return np.asarray(
        p.quantize_raw(np.asarray(intensity, dtype=np.float64).reshape(-1)), dtype=np.int64
    ).reshape(np.shape(intensity))


def run(project: str | Path, intensity: np.ndarray) -> RTLRun:
    """The RTL's raw action words (spills, ticks) on `intensity`, each spill from a reset."""
    project = Path(project)
    intensity = np.asarray(intensity, dtype=np.float64)
    if intensity.ndim != 2 or intensity.size == 0:
        raise ValueError("intensity must be a non-empty (spills, steps) array")
    words = input_words(project, intensity)
    with tempfile.TemporaryDirectory(prefix="spill-hls-rtl-") as tmp:
        root = Path(tmp)
        exe, build_s = build(project, root)
        inp, out = root / "inputs.txt", root / "outputs.txt"
        with open(inp, "w") as f:
            f.write("# spill-hls verify: raw sample words, one spill per line\n")
            for row in words:
                f.write(" ".join(str(int(x)) for x in row) + "\n")
        t0 = time.perf_counter()
        # the tables' $readmemh files are named relative to rtl/src/memfiles
        _run(
            [str(exe), str(inp), str(out)],
            run_timeout(words.size),
            "RTL simulation",
            "run",
            cwd=root / RTL_DIR / "src" / "memfiles",
        )
        run_s = time.perf_counter() - t0
        lines = out.read_text().splitlines()
    latency = [int(x.split()[-1]) for x in lines if x.startswith("# latency_cycles")]
    raw = np.array([int(x) for x in lines if x and not x.startswith("#")], dtype=np.int64)
    if raw.size != words.size or not latency:
        raise SpillHlsError(f"the RTL testbench wrote {raw.size} words for {words.size} ticks")
    return RTLRun(raw.reshape(words.shape), latency[0], build_s, run_s)


def check_rtl(
    project: str | Path, intensity: np.ndarray, emulator_raw: np.ndarray
) -> tuple[BitAccuracy, RTLRun]:
    """The RTL's words against the emulator's, every tick of every spill."""
    r = run(project, intensity)
    return compare(emulator_raw, r.raw), r
