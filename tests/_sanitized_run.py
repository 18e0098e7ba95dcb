"""Runs inside a Python whose spill_hls._core is the ASan+UBSan build (tests/test_sanitizers.py).

Usage: python _sanitized_run.py PKG_PARENT loop | pytest ARGS...
`loop` runs short closed loops of the emulator (GRU on two threads, PID, a dilated TCN, the
harmonic observer with a random beam gap in each spill) against the spill model; `pytest` runs
the given tests (the fixed-point fuzz) on the sanitized core.
"""

from __future__ import annotations

import sys

# The editable install's import hook would bring the normal build back: drop it, use the copy.
sys.meta_path[:] = [f for f in sys.meta_path if "ScikitBuild" not in type(f).__name__]
sys.path.insert(0, sys.argv[1])

import spill_hls._core as core  # noqa: E402

assert core.__file__.startswith(sys.argv[1]), core.__file__


def closed_loops() -> None:
    import torch

    from spill_hls.artifact import load_model
    from spill_hls.controllers import TCNController
    from spill_hls.convert.frontend import build_ir
    from spill_hls.convert.precision import HLSConfig
    from spill_hls.loop import run_loop
    from spill_hls.sim import SpillBatch
    from spill_hls.sim.gaps import random_gaps
    from spill_hls.sim.sets import evaluation_seeds
    from spill_hls.verify.emulator import EmulatedController

    torch.manual_seed(0)
    models = {
        "gru16": load_model("builtin:gru16"),
        "pid": load_model("builtin:pid"),
        "tcn": TCNController(4, 3, (1, 2, 4), clip=20.0).eval(),
    }
    models["observer"] = load_model("builtin:observer")
    spills = SpillBatch.draw(evaluation_seeds(6))
    gaps = torch.as_tensor(random_gaps(6, spills.config.cycles, seed=0))
    for name, ctrl in models.items():
        ir = build_ir(ctrl, HLSConfig(), name, {})
        emu = EmulatedController(ir, threads=2 if name == "gru16" else 1)
        with torch.no_grad():
            res = run_loop(emu, spills, observed=gaps if name == "observer" else None)
        assert bool(torch.isfinite(res.sdf).all()), name
        print(f"{name}: SDF {float(res.sdf.mean()):.4f} over {len(spills.seeds)} spills")


if __name__ == "__main__":
    if sys.argv[2] == "loop":
        closed_loops()
    else:
        import pytest

        sys.exit(pytest.main(sys.argv[3:]))
