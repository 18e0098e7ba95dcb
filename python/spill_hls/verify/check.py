"""`verify` of a project folder: the float model and the fixed-point emulator in the same closed loop
on the evaluation set, the emulator against the csim raw word for raw word, and the estimator's
latency and resources; one result object that the report and the CLI print.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from spill_hls.artifact import model_sha256, resolve_model_path
from spill_hls.controllers import TorchController
from spill_hls.controllers.base import spill_config_of
from spill_hls.convert.frontend import load_for_convert
from spill_hls.emulator import check_runs
from spill_hls.errors import SpillHlsError
from spill_hls.hls.project import MODEL_FILE
from spill_hls.ir import IR, load_ir
from spill_hls.loop import run_loop
from spill_hls.progress import CountingController, Reporter
from spill_hls.sim import SpillBatch, summarize
from spill_hls.sim.gaps import STRESS
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.verify.conversion import check_conversion, check_target_files
from spill_hls.verify.csim import BitAccuracy, check_bit_accuracy_sets, refuse_links
from spill_hls.verify.emulator import EmulatedController
from spill_hls.verify.reloaded import reloaded_design
from spill_hls.verify.stress import StressResult, gap_loop, stress_words


@dataclass
class VerifyResult:
    project: str
    name: str
    spills: int
    tolerance: float
    sdf_float: np.ndarray  # (spills,)
    sdf_fixed: np.ndarray
    action_float: np.ndarray  # (spills, T)
    action_fixed: np.ndarray
    intensity_float: np.ndarray
    intensity_fixed: np.ndarray
    overflows: dict[str, tuple[int, int]]
    bit: BitAccuracy | None
    estimate: dict[str, Any] | None = None
    notes: list[str] = field(default_factory=list)
    stress: StressResult | None = None  #: verify --stress
    synthesis: dict[str, Any] | None = None  #: an RTL project's measured figures (backends/rtl)

    @property
    def sdf_loss(self) -> np.ndarray:
        """SDF lost by the fixed-point controller, per spill (positive: the hardware regulates worse)."""
        return self.sdf_float - self.sdf_fixed

    @property
    def worst_spill(self) -> int:
        return int(np.argmax(self.sdf_loss))

    @property
    def overflow_total(self) -> int:
        return int(sum(s + w for s, w in self.overflows.values()))

    @property
    def failures(self) -> list[str]:
        out = []
        bad_float, bad_fixed = (int((~np.isfinite(v)).sum()) for v in (self.sdf_float, self.sdf_fixed))
        if bad_float or bad_fixed:  # NaN compares false with the tolerance: it must fail here (M14)
            out.append(
                f"SDF not finite (NaN or infinite actions) on {bad_float} spills of the float model "
                f"and {bad_fixed} of the fixed design"
            )
        if self.bit is not None and not self.bit.bit_exact:
            out.append(self.bit.summary())
        loss = float(self.sdf_loss.mean())
        if loss > self.tolerance:
            out.append(f"mean SDF loss {loss:.5f} exceeds the tolerance {self.tolerance:g}")
        elif -loss > self.tolerance:  # a design this much better than its model is not its conversion
            out.append(
                f"mean SDF loss {loss:.5f}: the fixed design beats its float model by more than the "
                f"tolerance {self.tolerance:g}, so it does not behave as the model does"
            )
        if self.estimate is not None:
            e = self.estimate
            if e["latency_us"] > e["budget_us"]:
                out.append(f"latency {e['latency_us']:.2f} us exceeds the {e['budget_us']:g} us budget")
            if not e.get("fits_resources", True):
                out.append(f"resources exceed the part {e['part']}")
        if self.stress is not None:
            out += self.stress.failures
        return out

    def summary(self) -> dict[str, Any]:
        """The --json object (and report.json's top level)."""
        f, x = summarize(torch.as_tensor(self.sdf_float)), summarize(torch.as_tensor(self.sdf_fixed))
        d: dict[str, Any] = {
            "project": self.project,
            "name": self.name,
            "spills": self.spills,
            "csim_checked": self.bit is not None,
            "bit_exact": None if self.bit is None else self.bit.bit_exact,
            "csim_spills": None if self.bit is None else self.bit.spills,
            "csim_mismatches": None if self.bit is None else self.bit.mismatches,
            "first_mismatch": (None if self.bit is None or self.bit.bit_exact else vars(self.bit.first[0])),
            "sdf_float_mean": f[0],
            "sdf_float_std": f[1],
            "sdf_fixed_mean": x[0],
            "sdf_fixed_std": x[1],
            "sdf_loss_mean": float(self.sdf_loss.mean()),
            "sdf_loss_max": float(self.sdf_loss.max()),
            "sdf_loss_worst_spill": self.worst_spill,
            "tolerance": self.tolerance,
            "overflows": self.overflow_total,
            "overflows_by_tensor": {
                k: {"saturations": s, "wraps": w} for k, (s, w) in self.overflows.items() if s or w
            },
        }
        if self.estimate is not None:
            for k in (
                "latency_cycles",
                "latency_us",
                "budget_us",
                "dsp",
                "lut",
                "ff",
                "bram",
                "lutram",
                "part",
                "clock_period_ns",
                "share",
                "units",
                "error_bands",
            ):
                if k in self.estimate:
                    d[k] = self.estimate[k]
            d["layers"] = self.estimate.get("layers")
        if self.stress is not None:
            d["stress"] = self.stress.summary()
        if self.synthesis is not None:
            d["synthesis"] = self.synthesis
        d["notes"] = self.notes
        d["passed"] = not self.failures
        d["failures"] = self.failures
        return d


def float_model(ir: IR, project: Path) -> tuple[TorchController, dict[str, Any], list[str]]:
    """The float controller the project was converted from (the project's copy, else its source
    in ir.json, checked by hash), and its description as `convert` records it."""
    src = ir.source.get("model")
    if not src:
        raise SpillHlsError(f"{project}/ir.json names no source model; cannot run the float reference")
    notes = []
    candidates = [str(project / MODEL_FILE), str(src)]
    if not str(src).startswith("builtin:"):
        candidates.append(str(project / Path(src).name))
    for c in candidates:
        try:
            path = resolve_model_path(c)
        except SpillHlsError:
            continue
        digest = model_sha256(path)
        if ir.source.get("sha256") and digest != ir.source["sha256"]:
            raise SpillHlsError(
                f"{path} has changed since the project was converted (sha256 differs); convert it again"
            )
        notes.append(f"float model: {c}" + (f" (copy of {src})" if c == candidates[0] else ""))
        controller, source, _ = load_for_convert(c)
        return controller, source, notes
    raise SpillHlsError(f"the source model {src} of {project} is not found, nor its {MODEL_FILE}")


def verify_project(
    project: str | Path,
    spills: int = 1000,
    tolerance: float = 0.005,
    csim_spills: int = 20,
    threads: int = 1,
    estimate: bool = True,
    constants: str | Path | None = None,
    plant: str | None = None,
    machine: str | None = None,
    stress: int = 0,
    reporter: Reporter | None = None,
    place: str | None = None,
) -> VerifyResult:
    """Run every check of `spill-hls verify` on a project folder; with `constants` (written for
    `machine`, default the loop's machine `plant`), on the design reloaded with them
    (verify/reloaded.py); with `stress` > 0, the stress sequences and that many gap spills too
    (verify/stress.py). `reporter`: where each stage's progress goes (None: nowhere)."""
    rep = reporter or Reporter(quiet=True)
    project = Path(project)
    refuse_links(project)
    ir = load_ir(project)
    check_runs(ir)  # the emulator's own refusal first, in one line
    with rep.stage("conversion: the model converted again and compared with ir.json"):
        controller, source, notes = float_model(ir, project)
        check_conversion(ir, controller, source, project)  # ir.json is the model's conversion, or one line
        check_target_files(ir, project)  # and the synthesis scripts are ir.json's
    notes.append("conversion: ir.json equals the float model converted again with its recorded configuration")
    controller.eval()
    # a model-based controller is evaluated on the machine it was built for (the default for others)
    loop_machine = spill_config_of(controller)
    if constants is not None:
        ir, controller, loop_machine, more = reloaded_design(ir, controller, constants, plant, machine)
        notes += more
    controller.eval()
    rep.release()  # the project passed its checks: the header and the checks' times now
    batch = SpillBatch.draw(evaluation_seeds(spills), loop_machine)
    ticks = batch.config.cycles
    with torch.no_grad():
        with rep.stage(f"float model, {spills} spills", ticks, "ticks") as st:
            ref = run_loop(CountingController(controller, st), batch)
        emu = EmulatedController(ir, threads=threads)
        with rep.stage(f"fixed point (emulator), {spills} spills", ticks, "ticks") as st:
            fix = run_loop(CountingController(emu, st), batch)
    rtl = ir.target.backend == "rtl"
    rtl_bit, synthesis = None, None
    sets = []  # what the csim checks, in one private build
    if csim_spills > 0 and rtl:  # Verilator's RTL, then yosys
        from spill_hls.hls.backends.rtl.verify import rtl_checks

        n = min(csim_spills, spills)
        with rep.stage(f"RTL: Verilator on {n} spills, every raw word; yosys"):
            rtl_bit, synthesis = rtl_checks(project, emu.inputs[:n], emu.raw[:n], place=place)
    elif csim_spills > 0:
        n = min(csim_spills, spills)
        sets.append((emu.inputs[:n], emu.raw[:n]))
    if stress > 0:
        stress_in, stress_raw, finite = stress_words(ir, batch.config.cycles)
        if csim_spills > 0 and not rtl:
            sets.append((stress_in, stress_raw))
    checked = []
    if sets:
        with rep.stage(f"csim: build, run {len(sets)} set(s) of spills, compare every raw word"):
            checked = check_bit_accuracy_sets(project, sets, constants=constants)
    bit = rtl_bit if rtl else (checked[0] if csim_spills > 0 else None)
    est = None
    if estimate:
        from spill_hls.estimate.estimate import estimate as _estimate
        from spill_hls.estimate.estimate import estimate_to_dict

        est = estimate_to_dict(_estimate(ir, budget_us=batch.config.dt * 1e6))  # the loop's tick
    stressed = None
    if stress > 0:
        gap_float, gap_fixed = gap_loop(ir, controller, batch.config, stress, threads)
        stress_bit = checked[-1] if csim_spills > 0 and not rtl else None
        stressed = StressResult(STRESS, finite, stress_bit, stress, gap_float, gap_fixed)
    return VerifyResult(
        project=str(project),
        name=ir.name,
        spills=spills,
        tolerance=tolerance,
        sdf_float=ref.sdf.double().numpy(),
        sdf_fixed=fix.sdf.double().numpy(),
        action_float=ref.action.double().numpy(),
        action_fixed=fix.action.double().numpy(),
        intensity_float=ref.intensity.double().numpy(),
        intensity_fixed=fix.intensity.double().numpy(),
        overflows=emu.overflows(),
        bit=bit,
        estimate=est,
        notes=notes + list(ir.warnings),
        stress=stressed,
        synthesis=synthesis,
    )
