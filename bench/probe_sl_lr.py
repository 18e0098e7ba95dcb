"""Learning-rate probe of GRU+SL: validation SDF along one long run, without early stopping.

The experiment cells (lr 1e-2, at most 300 steps, early stopping) leave the GRUs at or below
the PID; this shows how a lower rate trains.
Usage: python bench/probe_sl_lr.py --lr 1.5e-3 --steps 800 --batch 64 --hidden 16 [--loss sdf]
"""

from __future__ import annotations

import argparse
import time

from spill_hls.training.supervised import SLConfig, train_supervised


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--lr", type=float, default=1.5e-3)
    ap.add_argument("--steps", type=int, default=800)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--hidden", type=int, default=16)
    ap.add_argument("--train-spills", type=int, default=1000)
    ap.add_argument("--loss", choices=("sl", "sdf"), default="sl")
    args = ap.parse_args()
    cfg = SLConfig(
        kind="gru",
        hidden=args.hidden,
        train_spills=args.train_spills,
        steps=args.steps,
        batch=args.batch,
        lr=args.lr,
        patience=10**6,
        val_every=25,
        schedule="cosine",
        loss=args.loss,
    )
    t0 = time.perf_counter()
    result = train_supervised(cfg, progress=False)
    print("| step | training loss | validation SDF (64 spills) |\n|---|---|---|")
    for h in result.history:
        if "val_sdf" in h:
            print(f"| {h['step']} | {h['loss']:.4f} | {h['val_sdf']:.4f} |")
    print(f"\nwall {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
