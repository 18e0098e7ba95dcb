"""`spill-hls models`: the shipped models (builtin:NAME) with kind, size and validation SDF."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("models", help="list the shipped models (builtin:NAME)", description=__doc__)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from spill_hls.artifact import builtin_models, load_model_with_payload

    rows = [("NAME", "KIND", "PARAMS", "CLIP", "TRAIN SPILLS", "VAL SDF", "METHOD")]
    for name in builtin_models():
        ctrl, payload = load_model_with_payload(f"builtin:{name}")
        prov = payload["provenance"]
        val = prov.get("validation_sdf")
        rows.append(
            (
                f"builtin:{name}",
                payload["kind"],
                f"{ctrl.parameter_count():,}",
                "none" if ctrl.clip is None else f"{ctrl.clip:g} A",
                str(prov.get("train_spills", "?")),
                f"{val:.3f}" if isinstance(val, float) else "?",
                str(prov.get("method", "?")),
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
    return 0
