"""Fit the RTL cost model (spill_hls/estimate/rtl.py) on yosys's counts of generated designs and
test it on designs it was not fitted on: small PIDs, TCNs and GRUs at several widths and sizes,
every other one held out. Writes python/spill_hls/estimate/rtl_cost.json (the coefficients, the
fit set, the held-out errors) and bench/results/rtl_cost.md.

    python bench/fit_rtl_cost.py          # about 15 minutes on 2 shared cores
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from spill_hls.artifact import save_model
from spill_hls.controllers import GRUController, TCNController
from spill_hls.convert.frontend import build_ir, load_for_convert
from spill_hls.convert.precision import apply_overrides, load_config
from spill_hls.estimate import rtl as cost
from spill_hls.hls.backends.rtl.project import pipeline, write_rtl
from spill_hls.hls.backends.rtl.synth import synthesise
from spill_hls.hls.backends.rtl.trace import trace

RESULTS = Path(__file__).resolve().parent / "results" / "rtl_cost.md"
CACHE = Path(tempfile.gettempdir()) / "spill-hls-rtl-cost-cache.json"


def designs() -> list[tuple[str, Any, int, int | None]]:
    """(name, model or builtin, total width, table size) of every design, widths and sizes varied."""
    out: list[tuple[str, Any, int, int | None]] = [
        (f"pid-w{w}", "builtin:pid", w, None) for w in (12, 16, 20, 24)
    ]
    for seed, (ch, k, dil), widths in (
        (1, (2, 2, (1, 2)), (12, 16, 20)),
        (2, (3, 2, (1, 2)), (12, 16)),
        (3, (2, 3, (1, 2, 4)), (14, 18)),
        (4, (4, 2, (1,)), (12, 16)),
    ):
        torch.manual_seed(seed)
        m = TCNController(ch, k, dil, clip=30.0).eval()
        out += [(f"tcn{ch}k{k}d{len(dil)}-w{w}", m, w, None) for w in widths]
    for h, widths in ((2, (12, 16)), (3, (14,))):
        torch.manual_seed(10 + h)
        m = GRUController(h, clip=30.0).eval()
        out += [(f"gru{h}-w{w}", m, w, 256) for w in widths]
    return out


def measure(name: str, model: Any, width: int, table: int | None, work: Path) -> dict[str, Any]:
    path = model
    if not isinstance(model, str):
        path = work / f"{name}.pt"
        save_model(path, model)
    p = f"ap_fixed<{width},{max(6, width // 2 - 2)},AP_RND,AP_SAT>"
    cfg = apply_overrides(load_config(None), p, None, table, backend="rtl")
    controller, source, nm = load_for_convert(str(path))
    ir = build_ir(controller, cfg, nm, source)
    root = work / name
    root.mkdir()
    meta = write_rtl(ir, root)
    t = trace(ir)
    pipe = pipeline(t)
    f = cost.features(t.comb, int(pipe.reg_bits), int(meta["state_bits"]))
    t0 = time.perf_counter()
    s = synthesise(root)
    return {
        "name": name,
        "features": f,
        "lut": s.lut,
        "ff": s.ff,
        "bram": s.bram,
        "dsp": s.dsp,
        "yosys_s": time.perf_counter() - t0,
        "tool": s.tool,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    done: dict[str, Any] = json.loads(CACHE.read_text()) if CACHE.is_file() else {}
    with tempfile.TemporaryDirectory(prefix="fit-rtl-") as tmp:
        for name, model, width, table in designs():
            if name not in done:
                done[name] = measure(name, model, width, table, Path(tmp))
                CACHE.write_text(json.dumps(done))
            print(name, done[name]["lut"], done[name]["ff"], f"{done[name]['yosys_s']:.0f} s", flush=True)
    rows = [done[n] for n, *_ in designs()]
    fit, held = rows[0::2], rows[1::2]

    def mat(rs: list[dict[str, Any]], keys: tuple[str, ...]) -> np.ndarray:
        return np.array([[r["features"][k] for k in keys] for r in rs])

    lut_c = cost.fit_nonnegative(mat(fit, cost.LUT_FEATURES), np.array([r["lut"] for r in fit], float))
    ff_c = cost.fit_nonnegative(mat(fit, cost.FF_FEATURES), np.array([r["ff"] for r in fit], float))
    model = {"lut": lut_c.tolist(), "ff": ff_c.tolist()}
    for r in rows:
        p = cost.predict(r["features"], model)
        assert p is not None
        r["lut_model"], r["ff_model"] = p["lut"], p["ff"]
    err = [abs(r["lut_model"] - r["lut"]) / r["lut"] for r in held]
    ff_err = [abs(r["ff_model"] - r["ff"]) / r["ff"] for r in held]
    stamp = f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC"
    model.update(
        lut_features=list(cost.LUT_FEATURES),
        ff_features=list(cost.FF_FEATURES),
        fit_set=[r["name"] for r in fit],
        held_out=[r["name"] for r in held],
        held_out_median_lut_error=float(np.median(err)),
        held_out_worst_lut_error=float(np.max(err)),
        held_out_median_ff_error=float(np.median(ff_err)),
        tool=rows[0]["tool"],
        fitted=f"bench/fit_rtl_cost.py on {platform.node()}, {stamp}",
    )
    cost.COEFFICIENTS.write_text(json.dumps(model, indent=1) + "\n", encoding="utf-8")
    lines = [
        "# RTL cost model: fitted on yosys counts, tested on held-out designs",
        "",
        f"`python bench/fit_rtl_cost.py` on {platform.node()} ({platform.machine()}), {stamp}; "
        f"counts by {rows[0]['tool']}. Fit set: every other design below, the rest held out.",
        "",
        f"LUT = sum of coefficient x feature over {', '.join(cost.LUT_FEATURES)}: "
        + ", ".join(f"{k} {c:.4g}" for k, c in zip(cost.LUT_FEATURES, lut_c, strict=True))
        + ". FF: "
        + ", ".join(f"{k} {c:.4g}" for k, c in zip(cost.FF_FEATURES, ff_c, strict=True))
        + ".",
        "",
        f"Held-out ({len(held)} designs): median LUT error {100 * np.median(err):.1f} %, worst "
        f"{100 * np.max(err):.1f} %; median FF error {100 * np.median(ff_err):.1f} %.",
        "",
        "| design | set | yosys LUT | model LUT | yosys FF | model FF | BRAM36 | DSP | yosys s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        s = "fit" if r in fit else "held out"
        lines.append(
            f"| {r['name']} | {s} | {r['lut']} | {r['lut_model']:.0f} | {r['ff']} | {r['ff_model']:.0f} "
            f"| {r['bram']:g} | {r['dsp']} | {r['yosys_s']:.0f} |"
        )
    args.out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"held-out median LUT error {100 * np.median(err):.1f} %; wrote {args.out} and {cost.COEFFICIENTS}")


if __name__ == "__main__":
    main()
