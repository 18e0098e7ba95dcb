"""Bit accuracy: run a generated project's csim on the intensity sequences the emulator saw and
compare the raw action words at every step of every spill.

The csim is the project's own CMake build (`PROJECT/build/csim`; `cmake --build` decides what to
rebuild); its testbench reads one spill per line and writes one raw word per tick.
"""

from __future__ import annotations

import fcntl
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spill_hls.errors import SpillHlsError


@dataclass
class Mismatch:
    spill: int
    step: int
    emulator: int
    csim: int


@dataclass
class BitAccuracy:
    """The comparison of two raw-word traces (spills, steps)."""

    spills: int
    steps: int
    mismatches: int
    first: list[Mismatch] = field(default_factory=list)  # at most 10, in spill then step order

    @property
    def bit_exact(self) -> bool:
        return self.mismatches == 0

    def summary(self) -> str:
        if self.bit_exact:
            return f"bit-exact: {self.spills} spills x {self.steps} steps, every raw word equal"
        m = self.first[0]
        return (
            f"NOT bit-exact: {self.mismatches} of {self.spills * self.steps} words differ; "
            f"first at spill {m.spill}, step {m.step}: emulator {m.emulator}, csim {m.csim}"
        )


def _cmake_home(build: Path) -> Path | None:
    """The source folder a build folder was configured for (from its CMakeCache.txt), or None."""
    cache = build / "CMakeCache.txt"
    if not cache.is_file():
        return None
    with open(cache, encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("CMAKE_HOME_DIRECTORY:"):
                return Path(line.split("=", 1)[1].strip())
    return None


def _run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True)
    if r.returncode != 0:
        text = (r.stdout + r.stderr).decode("utf-8", errors="replace")
        tail = text.strip().splitlines()[-15:]
        raise SpillHlsError(f"csim build failed ({' '.join(cmd[:2])}...):\n" + "\n".join(tail))


@contextmanager
def _build_lock(build: Path) -> Iterator[None]:
    """Serialise builds of one build folder (two `verify` runs of one project at once)."""
    build.mkdir(parents=True, exist_ok=True)
    with open(build / ".spill-hls-build.lock", "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def build_csim(project: str | Path, build_type: str = "Release", build_dir: str | Path | None = None) -> Path:
    """The csim executable of `project`, configured (once) and built with cmake.

    `cmake --build` runs every time: CMake's own dependency tracking decides what is stale
    (firmware, testbench, the project's include/ headers, an external AP_TYPES_DIR), so a binary
    older than any of its inputs is never taken for the csim. Builds of one folder take a lock.
    """
    project = Path(project)
    if not (project / "CMakeLists.txt").is_file():
        raise SpillHlsError(f"{project}: no CMakeLists.txt (not a spill-hls project folder)")
    build = Path(build_dir) if build_dir is not None else project / "build"
    cmake = shutil.which("cmake")
    if cmake is None:
        raise SpillHlsError("cmake is not installed; it is needed to build the csim")
    with _build_lock(build):
        home = _cmake_home(build)
        if home is not None and home.resolve() != project.resolve():
            # a build folder copied along with the project: configured for another source folder
            (build / "CMakeCache.txt").unlink()
            shutil.rmtree(build / "CMakeFiles", ignore_errors=True)
            home = None
        if home is None:
            configure = [cmake, "-S", str(project), "-B", str(build)]
            if build_type:
                configure.append(f"-DCMAKE_BUILD_TYPE={build_type}")
            _run(configure)
        _run([cmake, "--build", str(build), "--target", "csim"])
    exe = build / "csim"
    if not exe.is_file():
        raise SpillHlsError(f"csim build did not produce {exe}")
    return exe


def run_csim(exe: str | Path, intensity: np.ndarray, constants: str | Path | None = None) -> np.ndarray:
    """Raw action words (spills, steps) of the csim on `intensity` (spills, steps), reset at each
    spill; with `constants`, an observer design's run-time constants file (its testbench reads it)."""
    intensity = np.asarray(intensity, dtype=np.float64)
    if intensity.ndim != 2 or intensity.size == 0:
        raise ValueError("intensity must be a non-empty (spills, steps) array")
    with tempfile.TemporaryDirectory(prefix="spill-hls-csim-") as tmp:
        inp, out = Path(tmp) / "inputs.txt", Path(tmp) / "outputs.txt"
        with open(inp, "w") as f:
            f.write("# spill-hls verify: the intensity samples the emulator saw, one spill per line\n")
            for row in intensity:
                f.write(" ".join(repr(float(x)) for x in row) + "\n")  # repr round-trips exactly
        extra = [] if constants is None else ["--constants", str(constants)]
        r = subprocess.run([str(exe), *extra, str(inp), str(out)], capture_output=True)
        if r.returncode != 0:
            text = (r.stdout + r.stderr).decode("utf-8", errors="replace").strip()
            raise SpillHlsError(f"csim failed (exit {r.returncode}): {text[-500:]}")
        raw = np.loadtxt(out, dtype=np.int64, ndmin=1)
    if raw.size != intensity.size:
        raise SpillHlsError(f"csim wrote {raw.size} words for {intensity.size} ticks")
    return raw.reshape(intensity.shape)


def compare(emulator_raw: np.ndarray, csim_raw: np.ndarray) -> BitAccuracy:
    """Every raw word of the emulator against the csim's."""
    a, b = np.asarray(emulator_raw, dtype=np.int64), np.asarray(csim_raw, dtype=np.int64)
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: emulator {a.shape}, csim {b.shape}")
    bad = np.argwhere(a != b)
    first = [Mismatch(int(k), int(t), int(a[k, t]), int(b[k, t])) for k, t in bad[:10]]
    return BitAccuracy(a.shape[0], a.shape[1], int(len(bad)), first)


def check_bit_accuracy(
    project: str | Path,
    intensity: np.ndarray,
    emulator_raw: np.ndarray,
    build_type: str = "Release",
    constants: str | Path | None = None,
) -> BitAccuracy:
    """Build (if needed) and run the project's csim on `intensity`; compare with the emulator's words."""
    exe = build_csim(project, build_type)
    return compare(emulator_raw, run_csim(exe, intensity, constants))
