"""Bit accuracy: run a generated project's csim on the intensity sequences the emulator saw and
compare the raw action words at every step of every spill.

The csim compared is one this module linked itself, from a copy of the project's sources in a
private temporary folder: never a `PROJECT/build/csim` (which a stale build, `cp -p` of an older
source or an unpacked archive can leave out of step with the sources), never through a symbolic
link, and every step (configure, build, run) with a time limit. Its testbench reads one spill per
line and writes one raw word per tick. The project's CMakeLists.txt and testbench are the project's
code: verify builds and runs them with the user's rights.
"""

from __future__ import annotations

import atexit
import os
import shutil
import signal
import stat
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


#: What a csim is built from: the project's build file and its C++ (firmware, testbench, the
#: ap/ac_types headers it ships, oneAPI's kernel); copied, nothing else of the folder is read.
SOURCES = ("CMakeLists.txt", "firmware", "tb", "include", "src")
#: The most bytes those sources may hold together (builtin:observer-gru16's are 0.18 MB,
#: builtin:gru64's 0.48 MB).
MAX_SOURCE_BYTES = 64 << 20
#: Time limits, s: CMake's configure, the compile, and the csim's run (a base plus a share per tick;
#: builtin:observer-gru16's csim took 66 us a tick at -O1 and 20 us at -O3 on a 2-core x86-64).
CONFIGURE_TIMEOUT_S = 300.0
BUILD_TIMEOUT_S = 900.0
RUN_TIMEOUT_S, RUN_TIMEOUT_PER_TICK_S = 60.0, 0.01


def refuse_links(project: str | Path) -> None:
    """One line if the project folder, or its `build` folder, is a symbolic link: verify writes its
    report into the one and must never be led by the other into a folder the project does not own."""
    project = Path(project)
    for p, what in ((project, "project folder"), (project / "build", "build folder")):
        if p.is_symlink():
            raise SpillHlsError(f"{p}: the {what} is a symbolic link; verify refuses links")


def _copy_file(src: Path, dest: Path, budget: list[int]) -> None:
    """Copy one regular file, opened without following a link (a file swapped for a link between
    the listing and the copy is refused too)."""
    try:
        fd = os.open(src, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError as exc:
        raise SpillHlsError(f"{src}: cannot read it as a plain file ({exc.strerror})") from None
    with os.fdopen(fd, "rb") as f:
        if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
            raise SpillHlsError(f"{src}: not a regular file; a project's sources are plain files")
        data = f.read(budget[0] + 1)
    budget[0] -= len(data)
    if budget[0] < 0:
        raise SpillHlsError(f"the csim sources of {src.parent} exceed {MAX_SOURCE_BYTES >> 20} MiB")
    dest.write_bytes(data)


def _copy_tree(src: Path, dest: Path, budget: list[int]) -> None:
    dest.mkdir()
    with os.scandir(src) as it:
        entries = sorted(it, key=lambda e: e.name)
    for e in entries:
        path = src / e.name
        if e.is_symlink():
            raise SpillHlsError(f"{path}: a symbolic link among the project's sources; verify refuses links")
        if e.is_dir(follow_symlinks=False):
            _copy_tree(path, dest / e.name, budget)
        else:
            _copy_file(path, dest / e.name, budget)


def stage_sources(project: str | Path, dest: str | Path) -> None:
    """Copy the project's csim sources (SOURCES) into the new folder `dest`: plain files and folders
    only, one line naming the first link or special file, bounded in size."""
    project, dest = Path(project), Path(dest)
    if not (project / "CMakeLists.txt").is_file():
        raise SpillHlsError(f"{project}: no CMakeLists.txt (not a spill-hls project folder)")
    refuse_links(project)
    dest.mkdir()
    budget = [MAX_SOURCE_BYTES]
    for name in SOURCES:
        path = project / name
        if path.is_symlink():
            raise SpillHlsError(f"{path}: a symbolic link among the project's sources; verify refuses links")
        if path.is_dir():
            _copy_tree(path, dest / name, budget)
        elif path.exists():
            _copy_file(path, dest / name, budget)


def _run(cmd: list[str], timeout: float, what: str, step: str, cwd: Path | None = None) -> str:
    """Run one step in its own process group, killed whole (make, the compiler) at its time limit;
    its output, or one SpillHlsError with the output's tail."""
    with subprocess.Popen(
        cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True
    ) as p:
        try:
            out, _ = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
            raise SpillHlsError(f"{what} ({step}) did not finish within {timeout:g} s; stopped") from None
    text = out.decode("utf-8", errors="replace")
    if p.returncode != 0:
        tail = text.strip().splitlines()[-15:]
        raise SpillHlsError(f"{what} failed ({step}, exit {p.returncode}):\n" + "\n".join(tail))
    return text


def _build(project: Path, root: Path, build_type: str) -> Path:
    cmake = shutil.which("cmake")
    if cmake is None:
        raise SpillHlsError("cmake is not installed; it is needed to build the csim")
    src, build = root / "src", root / "build"
    stage_sources(project, src)
    configure = [cmake, "-S", str(src), "-B", str(build)]
    if build_type:
        configure.append(f"-DCMAKE_BUILD_TYPE={build_type}")
    _run(configure, CONFIGURE_TIMEOUT_S, "csim build", "cmake configure")
    _run([cmake, "--build", str(build), "--target", "csim"], BUILD_TIMEOUT_S, "csim build", "compile")
    exe = build / "csim"
    if not exe.is_file():
        raise SpillHlsError(f"the csim build of {project} produced no csim executable")
    return exe


@contextmanager
def private_csim(project: str | Path, build_type: str = "Release") -> Iterator[Path]:
    """The csim of `project`, linked here from a copy of its sources in a temporary folder that is
    removed afterwards: what verify compares, so nothing left in the project folder is ever run."""
    with tempfile.TemporaryDirectory(prefix="spill-hls-csim-build-") as tmp:
        yield _build(Path(project), Path(tmp), build_type)


def build_csim(project: str | Path, build_type: str = "Release", build_dir: str | Path | None = None) -> Path:
    """Link a fresh csim of `project` (as `private_csim` does) in `build_dir`, a folder that must
    not exist yet, or (None) in a temporary folder removed when the interpreter exits."""
    if build_dir is None:
        root = Path(tempfile.mkdtemp(prefix="spill-hls-csim-build-"))
        atexit.register(shutil.rmtree, root, ignore_errors=True)
    else:
        root = Path(build_dir)
        root.mkdir(parents=True)
    return _build(Path(project), root, build_type)


def run_timeout(ticks: int) -> float:
    """The csim's time limit for `ticks` ticks."""
    return RUN_TIMEOUT_S + RUN_TIMEOUT_PER_TICK_S * ticks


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
        extra = [] if constants is None else ["--constants", str(Path(constants).absolute())]
        command = [str(exe), *extra, str(inp), str(out)]
        _run(command, run_timeout(intensity.size), "csim", "run", cwd=Path(tmp))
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
    """Link the project's csim privately, run it on `intensity`, compare with the emulator's words."""
    return check_bit_accuracy_sets(project, [(intensity, emulator_raw)], build_type, constants)[0]


def check_bit_accuracy_sets(
    project: str | Path,
    sets: list[tuple[np.ndarray, np.ndarray]],
    build_type: str = "Release",
    constants: str | Path | None = None,
) -> list[BitAccuracy]:
    """`check_bit_accuracy` for several (intensity, emulator words) sets, with one private build."""
    with private_csim(project, build_type) as exe:
        return [compare(raw, run_csim(exe, intensity, constants)) for intensity, raw in sets]
