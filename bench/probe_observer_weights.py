"""Where the self-calibrating observer's machine weights go, spill by spill (issue 16): N = 100
training spills of robustness case CASE (index into CASES), the observer with HYPOTHESES (JSON
ObserverHypotheses fields) on builtin:observer's constants; prints at ticks 30/100/200/429 how
many spills put most weight on each machine hypothesis and the mean largest weight, then the
SDF beside the fixed observer's.

    python bench/probe_observer_weights.py 'HYPOTHESES' CASE
"""

import json
import sys

import torch

from spill_hls.artifact import load_model
from spill_hls.controllers.observer import HarmonicObserver, ObserverHypotheses
from spill_hls.sim import SpillConfig, SpillModel
from spill_hls.sim.sets import training_seeds
from spill_hls.training.evaluate import batch_sdf
from spill_hls.training.robustness import CASES
from spill_hls.training.spills import draw

torch.set_num_threads(1)
base = SpillConfig()
cfg = CASES[int(sys.argv[2])][1](base)
N = 100
sp = draw(training_seeds(N), cfg, dtype=torch.float64)
P = load_model("builtin:observer").params
obs = HarmonicObserver(base, P, hypotheses=ObserverHypotheses(**json.loads(sys.argv[1])))
obs.strict = False
fx = HarmonicObserver(base, P)
fx.strict = False
sf = batch_sdf(fx, sp)
m = SpillModel.for_spills(sp)
st = m.initial_state(sp)
obs.reset(sp)
a = torch.zeros(N, dtype=torch.float64)
ss = []
for k in range(430):
    s = m.step(st, a)
    a = obs.step(s)
    ss.append(s)
    if k in (30, 100, 200, 429):
        w = torch.softmax(obs._loglik, 1).reshape(N, obs._ng, -1).sum(2)
        print(
            k,
            "argmax counts",
            torch.bincount(w.argmax(1), minlength=obs._ng).tolist(),
            f"mean max w {float(w.max(1).values.mean()):.2f}",
        )
s = torch.stack(ss, 1)
sa = s.mean(1) ** 2 / (s**2).mean(1)
print(f"sdf adaptive {float(sa.mean()):.4f} fixed {float(sf.mean()):.4f}")
d = sa - sf.double()
q = torch.quantile(d, torch.tensor([0.05, 0.25, 0.5, 0.75, 0.95], dtype=torch.float64))
print("diff quantiles", [round(float(x), 3) for x in q])
