"""Training probe of GRU+SL: which initialisation / optimiser setting trains faster at equal budget.

Each variant trains GRU-H on the same training spills, steps, batch and seed (no early stopping)
and is scored by the validation SDF of its final weights on --val-spills validation spills.
Variants (comma-separated, run one after another in this process):
  base      the current defaults of SLConfig / GRUController
  head=K    head weights re-drawn uniform(+-K/sqrt(H)) (larger actions from the start)
  head0     head weights and bias zero (starts as the open loop)
  zb=B      update-gate (z) bias B: the hidden state holds (integrates) by default
  hlr=M     Adam learning rate of the head multiplied by M
  emb=K     embeddings multiplied by K
  loss=sdf  SLConfig.loss: train on 1 - mean SDF of the batch instead of L_SL
Terms combine with '+', e.g. head=8+zb=2. Usage:
  python bench/probe_sl_train.py --variants base,head=8 --steps 300 --batch 64 --lr 1.5e-3
"""

from __future__ import annotations

import argparse
import math
import time

import torch

from spill_hls.sim.sets import validation_seeds
from spill_hls.training import supervised
from spill_hls.training.evaluate import per_spill_sdf
from spill_hls.training.supervised import SLConfig, train_supervised

_make = supervised.make_controller
_adam = torch.optim.Adam


def apply(variant: str, ctrl: torch.nn.Module) -> None:
    """Re-initialise `ctrl` in place as the variant says (same parameters, other values)."""
    h = ctrl.hidden
    with torch.no_grad():
        for term in variant.split("+"):
            name, _, val = term.partition("=")
            if name == "head":
                ctrl.head.weight.uniform_(-float(val) / math.sqrt(h), float(val) / math.sqrt(h))
            elif name == "head0":
                ctrl.head.weight.zero_()
                ctrl.head.bias.zero_()
            elif name == "zb":
                ctrl.cell.bias_ih[h : 2 * h].fill_(float(val))
                ctrl.cell.bias_hh[h : 2 * h].zero_()
            elif name == "emb":
                ctrl.embed_error.weight.mul_(float(val))
                ctrl.embed_action.weight.mul_(float(val))
            elif name in ("base", "hlr", "loss"):
                pass
            else:
                raise SystemExit(f"unknown variant term {term!r}")


def head_lr(variant: str) -> float:
    for term in variant.split("+"):
        if term.startswith("hlr="):
            return float(term[4:])
    return 1.0


def loss_name(variant: str) -> str:
    for term in variant.split("+"):
        if term.startswith("loss="):
            return term[5:]
    return "sl"


def run(variant: str, args: argparse.Namespace, seed: int) -> tuple[float, float, list]:
    def make(kind: str, hidden: int, clip: float | None):
        ctrl = _make(kind, hidden, clip)
        apply(variant, ctrl)
        return ctrl

    def adam(params, lr):
        params = list(params)
        m = head_lr(variant)
        if m == 1.0:
            return _adam(params, lr=lr)
        head = {id(p) for p in ctrl_ref[0].head.parameters()}
        return _adam(
            [
                {"params": [p for p in params if id(p) not in head]},
                {"params": [p for p in params if id(p) in head], "lr": lr * m},
            ],
            lr=lr,
        )

    ctrl_ref: list = []

    def make_and_keep(kind, hidden, clip):
        c = make(kind, hidden, clip)
        ctrl_ref[:] = [c]
        return c

    supervised.make_controller = make_and_keep
    supervised.torch.optim.Adam = adam
    try:
        cfg = SLConfig(
            kind="gru",
            hidden=args.hidden,
            train_spills=args.train_spills,
            steps=args.steps,
            batch=args.batch,
            lr=args.lr,
            seed=seed,
            grad_clip=args.grad_clip,
            patience=10**6,
            val_every=args.val_every,
            val_spills=64,
            schedule=args.schedule,
            loss=loss_name(variant),
        )
        t0 = time.perf_counter()
        res = train_supervised(cfg, progress=False)
        wall = time.perf_counter() - t0
    finally:
        supervised.make_controller = _make
        supervised.torch.optim.Adam = _adam
    # score the final weights on val spills (train_supervised returns the best validated ones)
    final = float(per_spill_sdf(res.controller, validation_seeds(args.val_spills)).mean())
    curve = [round(h["val_sdf"], 3) for h in res.history if "val_sdf" in h]
    return final, wall, curve


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--variants", default="base")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--lr", type=float, default=1.5e-3)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--hidden", type=int, default=16)
    ap.add_argument("--grad-clip", type=float, default=1.0)
    ap.add_argument("--schedule", default="cosine")
    ap.add_argument("--train-spills", type=int, default=1000)
    ap.add_argument("--val-spills", type=int, default=128)
    ap.add_argument("--val-every", type=int, default=50)
    args = ap.parse_args()
    print(f"# {vars(args)}", flush=True)
    print(
        "| variant | seed | lr | steps | batch | val SDF (64) every "
        f"{args.val_every} steps | best-validated weights: val SDF ({args.val_spills}) | wall |",
        flush=True,
    )
    print("|---|---|---|---|---|---|---|---|", flush=True)
    for seed in (int(s) for s in args.seeds.split(",")):
        for v in args.variants.split(","):
            final, wall, curve = run(v, args, seed)
            print(
                f"| {v} | {seed} | {args.lr:g} | {args.steps} | {args.batch} | "
                f"{' / '.join(f'{c:.3f}' for c in curve)} | {final:.4f} | {wall:.0f} s |",
                flush=True,
            )


if __name__ == "__main__":
    main()
