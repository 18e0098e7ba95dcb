"""ASan + UBSan in the test suite: the C++ core (emulator and fixed-point bindings) rebuilt with
-fsanitize=address,undefined runs short closed loops and the fixed-point fuzz, and one generated
csim built the same way runs its ctest and hostile inputs. Any finding fails: the sanitizers abort
(-fno-sanitize-recover=all) and their reports on stderr are checked for.

The sanitized core is cached in the spill-hls cache folder under a hash of its sources and flags
(about 40 s to build on two cores; then seconds).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import spill_hls
from spill_hls.convert.api import convert
from spill_hls.ir import load_ir
from spill_hls.ir.precision import Precision
from spill_hls.sim.gaps import stress_spills
from spill_hls.vendor import cache_dir

REPO = Path(__file__).resolve().parents[1]
CPP = REPO / "cpp"
CXX = shutil.which("g++")
FLAGS = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g", "-O1"]
FINDINGS = ("AddressSanitizer", "runtime error:", "LeakSanitizer", "UndefinedBehaviorSanitizer")

pytestmark = pytest.mark.skipif(
    CXX is None or shutil.which("cmake") is None or not sys.platform.startswith("linux"),
    reason="g++, cmake and Linux are needed for the sanitizer builds",
)


def _runtime(lib: str) -> str:
    path = subprocess.run([CXX, f"-print-file-name={lib}"], capture_output=True, text=True).stdout.strip()
    if not os.path.isabs(path):
        if os.environ.get("SPILL_HLS_REQUIRE_SANITIZERS"):  # CI: a missing runtime fails, never skips (L15)
            pytest.fail(f"{lib} (the sanitizer runtime) is missing; SPILL_HLS_REQUIRE_SANITIZERS is set")
        pytest.skip(f"{lib} (the sanitizer runtime) is not installed")
    return path


def _build_core(target: Path) -> None:
    pybind11 = pytest.importorskip("pybind11", reason="pybind11 is needed to build the sanitized core")
    incs = [f"-I{CPP}", f"-I{pybind11.get_include()}", f"-I{sysconfig.get_paths()['include']}"]
    incs.append(
        f"-I{CPP.parent / 'hls_templates' / 'firmware'}"
    )  # the firmware's plain headers, as CMake does
    version = f'-DSPILL_HLS_VERSION="{spill_hls.__version__}"'  # what CMake passes the module
    generated = target.parent / f".gen-{os.getpid()}"  # the ops list, by CMake's own rule
    subprocess.run(
        [
            "cmake",
            f"-DSPILL_HLS_OPS_DIR={CPP / 'emulator' / 'ops'}",
            f"-DSPILL_HLS_OPS_OUT={generated / 'emulator' / 'all_ops.hpp'}",
            "-P",
            str(CPP / "emulator" / "ops.cmake"),
        ],
        check=True,
        capture_output=True,
    )
    incs.append(f"-I{generated}")
    sources = sorted((CPP / "bindings").glob("*.cpp"))
    work = target.parent / f".build-{os.getpid()}"
    work.mkdir(parents=True, exist_ok=True)

    def compile_one(src: Path) -> Path:
        obj = work / (src.stem + ".o")
        subprocess.run(
            [
                CXX,
                "-std=c++17",
                *FLAGS,
                "-ffp-contract=off",
                "-fPIC",
                version,
                *incs,
                "-c",
                str(src),
                "-o",
                str(obj),
            ],
            check=True,
            capture_output=True,
        )
        return obj

    with ThreadPoolExecutor(2) as pool:
        objs = list(pool.map(compile_one, sources))
    subprocess.run(
        [CXX, "-shared", *FLAGS, *map(str, objs), "-o", str(work / target.name)],
        check=True,
        capture_output=True,
    )
    os.replace(work / target.name, target)
    shutil.rmtree(work, ignore_errors=True)
    shutil.rmtree(generated, ignore_errors=True)


@pytest.fixture(scope="module")
def sanitized(tmp_path_factory) -> tuple[Path, dict[str, str]]:
    """(folder holding a spill_hls copy with the sanitized _core, environment to run it in)."""
    preload = f"{_runtime('libasan.so')} {_runtime('libubsan.so')}"
    digest = hashlib.sha256(" ".join(FLAGS).encode())
    firmware = REPO / "hls_templates" / "firmware"  # the emulator includes the observer's kernel
    for f in [*sorted(CPP.rglob("*")), *sorted(firmware.glob("*.h"))]:
        if f.is_file():
            digest.update(f.relative_to(REPO).as_posix().encode() + f.read_bytes())
    digest.update(subprocess.run([CXX, "--version"], capture_output=True).stdout)
    digest.update(sys.version.encode())
    ext = sysconfig.get_config_var("EXT_SUFFIX")
    core = cache_dir() / f"asan-core-{digest.hexdigest()[:16]}" / f"_core{ext}"
    if not core.is_file():
        core.parent.mkdir(parents=True, exist_ok=True)
        _build_core(core)
    root = tmp_path_factory.mktemp("asan")
    pkg = Path(spill_hls.__file__).parent
    shutil.copytree(pkg, root / "spill_hls", ignore=shutil.ignore_patterns("_core*", "__pycache__"))
    shutil.copy2(core, root / "spill_hls" / core.name)
    # Python itself leaks by design (no leak check there); a huge allocation returns NULL, so numpy
    # raises MemoryError as it does without the sanitizer.
    env = dict(
        os.environ,
        LD_PRELOAD=preload,
        ASAN_OPTIONS="detect_leaks=0:allocator_may_return_null=1",
        UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1",
        PYTHONDONTWRITEBYTECODE="1",
    )
    return root, env


def _check(r: subprocess.CompletedProcess) -> None:
    found = [k for k in FINDINGS if k in r.stderr]
    assert r.returncode == 0 and not found, (found, r.stdout[-2000:], r.stderr[-6000:])


def test_closed_loops_on_the_sanitized_emulator(sanitized):
    root, env = sanitized
    r = subprocess.run(
        [sys.executable, str(REPO / "tests" / "_sanitized_run.py"), str(root), "loop"],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    _check(r)
    assert all(f"{n}: SDF" in r.stdout for n in ("gru16", "pid", "tcn", "observer"))


def test_fixed_point_fuzz_on_the_sanitized_core(sanitized):
    root, env = sanitized
    tests = [
        str(REPO / "tests" / t)
        for t in (
            "test_fixed_fast.py",
            "test_fixed_api.py",
            "test_fixed_api_inputs.py",
            "test_fixed_props.py::test_laws",
        )
    ]
    r = subprocess.run(
        [
            sys.executable,
            str(REPO / "tests" / "_sanitized_run.py"),
            str(root),
            "pytest",
            "-q",
            "-x",
            "-p",
            "no:cacheprovider",
            *tests,
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=400,
        cwd=root,
    )
    _check(r)
    assert " passed" in r.stdout and "failed" not in r.stdout


def test_generated_csim_under_sanitizers(tmp_path):
    proj = tmp_path / "gru16"
    convert("builtin:gru16", proj)
    build = tmp_path / "build"
    subprocess.run(
        [
            "cmake",
            "-S",
            str(proj),
            "-B",
            str(build),
            "-DCMAKE_BUILD_TYPE=",
            f"-DCMAKE_CXX_FLAGS={' '.join(FLAGS)}",
        ],
        check=True,
        capture_output=True,
    )
    subprocess.run(["cmake", "--build", str(build), "-j2"], check=True, capture_output=True)
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1", UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    _check(
        subprocess.run(
            ["ctest", "--test-dir", str(build), "--output-on-failure"],
            capture_output=True,
            text=True,
            env=env,
        )
    )
    hostile = tmp_path / "hostile.txt"
    hostile.write_text(
        "# hostile inputs\nnan -nan inf -inf 1e308 -1e308 5e-324 0 -0 1e99999 0x1p-3\n"
        + " ".join(["1.0"] * 5000)
        + "\n\n1.0\n"
    )
    _check(
        subprocess.run(
            [str(build / "csim"), str(hostile), str(tmp_path / "out.txt")],
            capture_output=True,
            text=True,
            env=env,
        )
    )


def test_h3_observer_csim_has_no_float_cast_overflow_on_gaps(tmp_path):
    """builtin:observer's csim under UBSan with float-cast-overflow and float-divide-by-zero (not
    part of -fsanitize=undefined in GCC) on beam gaps, no beam and floor/ceiling samples: a NaN of
    its float32 state reached int() in exp_f before the fix (review H3)."""
    proj = tmp_path / "observer"
    convert("builtin:observer", proj)
    ir = load_ir(proj)
    floor = Precision.parse(ir.input_precision).min_value + 1.0
    spills = stress_spills(ir.layers[0].cycles, floor=floor, ceiling=1.0e6)
    build = tmp_path / "build"
    flags = [*FLAGS, "-fsanitize=float-cast-overflow,float-divide-by-zero"]
    subprocess.run(
        [
            "cmake",
            "-S",
            str(proj),
            "-B",
            str(build),
            "-DCMAKE_BUILD_TYPE=",
            f"-DCMAKE_CXX_FLAGS={' '.join(flags)}",
        ],
        check=True,
        capture_output=True,
    )
    subprocess.run(["cmake", "--build", str(build), "--target", "csim"], check=True, capture_output=True)
    inputs = tmp_path / "stress.txt"
    inputs.write_text("".join(" ".join(repr(float(v)) for v in row) + "\n" for row in spills))
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1", UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    _check(
        subprocess.run(
            [str(build / "csim"), str(inputs), str(tmp_path / "out.txt")],
            capture_output=True,
            text=True,
            env=env,
        )
    )
