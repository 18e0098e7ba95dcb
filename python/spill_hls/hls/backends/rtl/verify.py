"""`spill-hls verify` of an RTL project: Verilator's run of the RTL against the emulator word for
word, then yosys's synthesis (and with --place ecp5 nextpnr's place and route), as one dict beside
the estimate (`--json`'s `synthesis`) and the lines the summary prints."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from spill_hls.estimate.rtl import load, predict
from spill_hls.hls.backends.rtl.simulate import check_rtl, meta
from spill_hls.hls.backends.rtl.synth import DEFAULT_ECP5, place_ecp5, synthesise
from spill_hls.ir import load_ir
from spill_hls.verify.csim import BitAccuracy


def rtl_checks(
    project: str | Path,
    intensity: np.ndarray,
    emulator_raw: np.ndarray,
    synth: bool = True,
    place: str | None = None,
    place_part: str = DEFAULT_ECP5,
) -> tuple[BitAccuracy, dict[str, Any]]:
    """The bit-exact check and what synthesis measured (`place`: None or "ecp5")."""
    project = Path(project)
    ir = load_ir(project)
    bit, run = check_rtl(project, intensity, emulator_raw)
    clock = float(ir.target.clock_period_ns)
    out: dict[str, Any] = {
        "latency_cycles": run.latency_cycles,
        "latency_ns": run.latency_cycles * clock,
        "clock_period_ns": clock,
        "simulator_build_s": run.build_s,
        "simulation_s": run.run_s,
    }
    model = load()
    est = predict(meta(project)["features"], model) if model is not None else None
    if est is not None and model is not None:
        out["model_estimate"] = {
            **est,
            "fit_designs": len(model["fit_set"]),
            "held_out_median_lut_error": model["held_out_median_lut_error"],
        }
    if synth:
        s = synthesise(project)
        out.update({k: v for k, v in s.to_dict().items() if k not in ("fmax_mhz", "place")})
        out["fmax_mhz"] = None
    if place == "ecp5":
        p = place_ecp5(project, place_part, clock_mhz=1e3 / clock)
        out["place"] = p
        out["fmax_mhz"] = p["fmax_mhz"]
        out["latency_placed_ns"] = run.latency_cycles * 1e3 / p["fmax_mhz"]
    return bit, out


def synthesis_lines(s: dict[str, Any]) -> list[str]:
    """The summary's lines of an RTL project's measured figures."""
    lines = [
        f"  latency    {s['latency_cycles']} cycles at {s['clock_period_ns']:g} ns = "
        f"{s['latency_ns'] / 1e3:.3f} us (measured in Verilator's simulation)"
    ]
    if "lut" in s:
        lines.append(
            f"  synthesised by {s['tool']} in {s['wall_s']:.0f} s: LUT {s['lut']}, FF {s['ff']}, "
            f"CARRY {s['carry']}, DSP {s['dsp']}, BRAM36 {s['bram']:g}, LUTRAM/SRL {s['lutram']}"
        )
    m = s.get("model_estimate")
    if m:
        err = 100 * m["held_out_median_lut_error"]
        lines.append(
            f"  RTL model  LUT {m['lut']:.0f}, FF {m['ff']:.0f} (estimate: fitted on yosys counts of "
            f"{m['fit_designs']} designs, held-out median LUT error {err:.0f} %)"
        )
    p = s.get("place")
    if p:
        verdict = "meets" if p["meets_target"] else "FAILS"
        lines.append(
            f"  placed     {p['part']} by {p['tool']}: Fmax {p['fmax_mhz']:.1f} MHz ({verdict} "
            f"{p['target_mhz']:g} MHz); latency {s['latency_placed_ns']:.1f} ns at the placed Fmax"
        )
    return lines
