"""Render the project's files from the IR with Jinja (hls_templates/); the templates hold all C++ text."""

from __future__ import annotations

from pathlib import Path

import jinja2

from spill_hls import __version__
from spill_hls.hls.backends import Backend, backend_unit
from spill_hls.hls.constants import VERSION, block_words, constants_op, design_hash
from spill_hls.hls.kernels import KERNELS_FILE, kernels_header
from spill_hls.hls.paths import templates_dir
from spill_hls.ir import IR, Const, Op
from spill_hls.ir.precision import Precision
from spill_hls.untrusted import code_span

#: The host side of an observer's run-time constants (README "Run-time constants").
CONSTANTS_FILE = ("tb/constants.h.j2", "tb/constants.h")


def static_headers() -> list[str]:
    """The plain C++ headers of every project (no template syntax, checked by clang-format as they
    are): kernels.h, put together from its pieces (hls/kernels.py), and the headers of
    hls_templates/firmware it includes, copied verbatim."""
    return sorted([KERNELS_FILE, *(f"firmware/{p.name}" for p in (templates_dir() / "firmware").glob("*.h"))])


def static_header_text(rel: str) -> str:
    """The text of one of `static_headers()`."""
    return kernels_header() if rel == KERNELS_FILE else (templates_dir() / rel).read_text(encoding="utf-8")


def literal(v: float) -> str:
    """A C++ double literal that parses back to exactly `v`."""
    if v == 0.0:
        return "0.0"
    r = repr(float(v))
    return r if any(ch in r for ch in ".en") else r + ".0"


#: The C integer that holds a raw word of up to this many bits (signed, unsigned), narrowest first.
_C_INTS = [
    (8, "signed char", "unsigned char"),
    (16, "short", "unsigned short"),
    (32, "int", "unsigned"),
    (64, "long long", "unsigned long long"),
]


def raw_type(precision: Precision) -> str:
    """The raw-word type of constants of `precision`: SPILL_RAW_T(C integer, ap_int<W>) for ap_fixed
    (spill_types.h), the C integer for ac_fixed."""
    f = precision
    ctype = next(s if f.signed else u for bits, s, u in _C_INTS if f.width <= bits)
    if f.family == "ac":
        return ctype
    return f"SPILL_RAW_T({ctype}, {'ap_int' if f.signed else 'ap_uint'}<{f.width}>)"


def raw_literals(c: Const) -> list[str]:
    """The raw integers of `c` as C++ integer literals (the type of the array converts them exactly)."""
    return [str(r) if -(1 << 31) < r < (1 << 31) else f"{r}LL" for r in c.raw]


def weight_precision(layer: Op) -> str:
    consts = layer.constants()
    return str(consts[0].precision) if consts else "-"


def environment(backend: Backend | None = None) -> jinja2.Environment:
    """The templates of hls_templates/, with `backend`'s own folder searched first."""
    folders = ([str(backend.folder)] if backend is not None else []) + [str(templates_dir())]
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(folders),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["code_span"] = code_span
    return env


def _constants_context(ir: IR) -> dict[str, object]:
    """The run-time constants of the design's observer, if it has one: the op, the top's extra
    parameter, and the header and nominal block tb/constants.h holds."""
    op = constants_op(ir)
    if op is None:
        return {"consts_op": None, "consts_param": ""}
    header = {
        "version": VERSION,
        "hash": design_hash(ir),
        "nominal": [f"0x{w:08x}u" for w in block_words(op).tolist()],
    }
    return {
        "consts_op": op,
        "consts_param": f", const spill::{op.name}_consts &constants",
        "consts_header": header,
    }


def render_project(
    ir: IR, extra: dict[str, object] | None = None, only: tuple[str, ...] | None = None
) -> dict[str, str]:
    """{relative path: text} of every rendered file (or of the rendered files named in `only`)."""
    backend = backend_unit(ir.target.backend)
    env = environment(backend)
    out = ir.output.precision
    ctx = {
        "ir": ir,
        "version": __version__,
        "raw_literals": raw_literals,
        "raw_type": raw_type,
        "weight_precision": weight_precision,
        "out_frac": out.frac,
        "bound_literal": literal(ir.output.bound_raw * out.lsb),
        "schedule": backend.schedule,
        "unroll_spelling": backend.unroll_spelling,
        **_constants_context(ir),
        **(extra or {}),
    }
    todo = [*backend.files] + ([CONSTANTS_FILE] if ctx["consts_op"] is not None else [])
    wanted = [(src, dst) for src, dst in todo if only is None or dst in only]
    files = {dst: env.get_template(src).render(**ctx) for src, dst in wanted}
    if only is None and backend.generate is None:  # the C++ headers of the HLS backends
        files.update({rel: static_header_text(rel) for rel in static_headers()})
        files.update({dst: (backend.folder / src).read_text(encoding="utf-8") for src, dst in backend.copied})
    return files


def write_rendered(files: dict[str, str], root: Path) -> None:
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
