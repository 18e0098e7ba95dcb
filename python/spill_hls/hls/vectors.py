"""A project's test vectors as data, computed at conversion (convert/vectors.py) and handed to the
backend: the testbench's files (tb_data/) and a JSON form that keeps every float exactly, so a
project can be rendered again from its ir.json and its vectors with no model and no torch.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from spill_hls.errors import SpillHlsError


@dataclass
class Vectors:
    """The testbench's inputs, the float model's actions on them and the bound the csim must keep."""

    intensity: np.ndarray  # (spills, steps)
    expected: np.ndarray  # (spills, steps), float model's actions
    tolerance: float
    bound_kind: str  # "worst-case" | "sanity"
    seeds: list[int]  # the spill-model seeds of the rows
    loop: str = "open-loop"  # whose intensity: "open-loop", or "closed-loop" under the float model
    #: (spills, steps) the emulator's raw action words on `intensity` (hls/self_check.py), computed
    #: by convert and written as tb_data/expected_raw.txt, the project's own bit-exact ctest
    expected_raw: np.ndarray | None = None

    def to_json(self) -> str:
        """The vectors as JSON (Python's float repr: every value read back exactly)."""
        return json.dumps(
            {
                "format": VECTORS_FORMAT,
                "intensity": self.intensity.tolist(),
                "expected": self.expected.tolist(),
                "tolerance": self.tolerance,
                "bound_kind": self.bound_kind,
                "seeds": list(self.seeds),
                "loop": self.loop,
                **({} if self.expected_raw is None else {"expected_raw": self.expected_raw.tolist()}),
            }
        )

    @staticmethod
    def from_json(text: str) -> Vectors:
        """Read `to_json`'s text back; one-line error if it is not that."""
        try:
            d = json.loads(text)
            if d.get("format") != VECTORS_FORMAT:
                raise ValueError(f"format {d.get('format')!r}, not {VECTORS_FORMAT!r}")
            intensity = np.asarray(d["intensity"], dtype=np.float64)
            expected = np.asarray(d["expected"], dtype=np.float64)
            if intensity.ndim != 2 or expected.shape != intensity.shape or not intensity.size:
                raise ValueError("intensity and expected must be the same (spills, steps) shape")
            raw = None if d.get("expected_raw") is None else np.asarray(d["expected_raw"], dtype=np.int64)
            if raw is not None and raw.shape != intensity.shape:
                raise ValueError("expected_raw must be the intensity's (spills, steps) shape")
            return Vectors(
                intensity,
                expected,
                float(d["tolerance"]),
                str(d["bound_kind"]),
                [int(s) for s in d["seeds"]],
                str(d["loop"]),
                raw,
            )
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise SpillHlsError(f"vectors: not a spill-hls vectors file ({exc})") from None

    def template_context(self) -> dict[str, Any]:
        """What the project's templates say of the vectors (testbench sizes, the bound, the seeds)."""
        return {
            "spills": self.intensity.shape[0],
            "steps": self.intensity.shape[1],
            "tolerance": self.tolerance,
            "bound_kind": self.bound_kind,
            "loop": self.loop,
            "seeds": f"{self.seeds[0]}..{self.seeds[-1]}",
        }


#: The `format` of a vectors JSON file.
VECTORS_FORMAT = "spill-hls-vectors"


def write_tb_data(v: Vectors, root: Path) -> None:
    """The project's tb_data/inputs.txt and expected.txt (what the testbench reads)."""
    d = root / "tb_data"
    d.mkdir(exist_ok=True)
    with open(d / "inputs.txt", "w") as f:
        f.write(
            f"# spill-hls testbench input: {v.intensity.shape[0]} spills x {v.intensity.shape[1]} ticks, "
            "one spill per line, normalised intensity samples s\n"
            f"# open-loop spills (spill_hls.sim, zero action), evaluation seeds {v.seeds[0]}..{v.seeds[-1]}\n"
        )
        for row in v.intensity:
            f.write(" ".join(repr(float(x)) for x in row) + "\n")
    with open(d / "expected.txt", "w") as f:
        f.write("# spill-hls expected actions of the float model, one line per tick, spill after spill\n")
        f.write("# kind float\n")
        f.write(f"# tolerance {v.tolerance!r}\n")
        f.write(f"# bound {v.bound_kind}\n")
        for x in v.expected.reshape(-1):
            f.write(repr(float(x)) + "\n")
    if v.expected_raw is not None:
        from spill_hls.hls.self_check import write_expected_raw

        write_expected_raw(v.expected_raw, d)


def __getattr__(name: str) -> Any:
    """The float model's side (float_actions, make_vectors, ...) lives in convert/vectors.py; the
    names are still found here, imported on first use, so this module itself imports no torch."""
    if name in ("float_actions", "make_vectors", "open_loop_intensity", "closed_loop_intensity", "SPILLS"):
        from spill_hls.convert import vectors

        return getattr(vectors, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
