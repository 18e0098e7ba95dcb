"""Which identified parameters cost SDF: observers rebuilt for parts of one adaptation cell's
identified machine, on its true machine.

    python bench/probe_adaptation_ablation.py CELL.json [SPILLS]
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace

import torch

from spill_hls.sim import SpillConfig
from spill_hls.sim.plant import parse_pairs
from spill_hls.sim.sets import evaluation_seeds
from spill_hls.training.adaptation import _observer_for
from spill_hls.training.evaluate import batch_sdf
from spill_hls.training.spills import draw

torch.set_num_threads(1)
cell = json.load(open(sys.argv[1]))
fields = cell["cell"]["machine"].items()
true = SpillConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields})
step = next(s for s in cell["steps"] if s.get("deployed", "identified" in s))  # the first deployed
ident = parse_pairs(step["controller"])
nom = SpillConfig()
b = draw(evaluation_seeds(int(sys.argv[2]) if len(sys.argv) > 2 else 100), true)
variants = {
    "matched": true,
    "identified": ident,
    "ident no lines": replace(ident, extra_lines=(), extra_amps=()),
    "ident no lines no mains": replace(
        ident, extra_lines=(), extra_amps=(), mains_freq=nom.mains_freq, harmonics=nom.harmonics
    ),
    "latency+slow only": replace(
        nom, latency=ident.latency, slow_fraction=ident.slow_fraction, slow_mean=ident.slow_mean
    ),
    "latency only": replace(nom, latency=ident.latency),
}
for k, cfg in variants.items():
    print(f"{k:28s} {float(batch_sdf(_observer_for(cfg), b).mean()):.4f}", flush=True)
