"""Can the slow-channel share be identified within a spill from the intensity alone? (issue 16,
a negative result.) The observer's transit Kalman filter, for a grid of slow shares x release
stds, run on the intensity of 100 training spills closed by builtin:observer on a machine of slow
share TRUE; prints, at ticks 50/100/200/430, how many spills' likelihood (profiled over the
release std) is highest at each share of the grid (0.3 .. 0.7).

    python bench/probe_transit_identification.py TRUE
"""

import sys
from dataclasses import replace

import numpy as np
import torch

from spill_hls.artifact import load_model
from spill_hls.controllers import HarmonicObserver
from spill_hls.loop import run_loop
from spill_hls.sim import SpillConfig
from spill_hls.sim.model import transit_cycle_system
from spill_hls.sim.sets import training_seeds
from spill_hls.training.spills import draw

torch.set_num_threads(1)
base = SpillConfig()
true = float(sys.argv[1])
cfg = replace(base, slow_fraction=true)
sp = draw(training_seeds(100), cfg, dtype=torch.float64)
obs = HarmonicObserver(cfg, load_model("builtin:observer").params)
with torch.no_grad():
    s = run_loop(obs, sp).intensity.to(torch.float64)
print(s.shape)
phis = [0.3, 0.4, 0.5, 0.6, 0.7]
sig = [0.1, 0.2, 0.4, 0.8, 1.6]
B, T = s.shape
res = np.zeros((len(phis), len(sig), B))
marks: dict[int, np.ndarray] = {}
for i, ph in enumerate(phis):
    a, b, h, d = transit_cycle_system(replace(base, slow_fraction=ph))
    nc = a.shape[0]
    f = np.zeros((nc + 2, nc + 2))
    f[:nc, :nc] = a
    f[:nc, nc] = b
    f[nc + 1, nc] = 1
    F = torch.tensor(f, dtype=torch.float64)
    H = torch.tensor(np.concatenate([h, [float(d)], [0]]) * base.r_nom)
    for j, sg in enumerate(sig):
        Q = torch.zeros(nc + 2, nc + 2, dtype=torch.float64)
        Q[nc, nc] = sg**2
        x = torch.zeros(B, nc + 2, dtype=torch.float64)
        x[:, nc] = 1
        P = Q.expand(B, nc + 2, nc + 2).clone()
        ll = torch.zeros(B, dtype=torch.float64)
        for k in range(T):
            y = s[:, k]
            ph_ = P @ H
            v = ph_ @ H + (0.01 * y.clamp(min=0.05)) ** 2 + 1e-6
            inn = y - x @ H
            ll -= 0.5 * (inn**2 / v + torch.log(v))
            g = ph_ / v[:, None]
            x = x + g * inn[:, None]
            P = P - g[:, :, None] * ph_[:, None, :]
            x = x @ F.T
            x[:, nc] = 1
            P = F @ P @ F.T + Q
            if k in (50, 100, 200):
                marks.setdefault(k, np.zeros((len(phis), len(sig), B)))[i, j] = ll.numpy()
        res[i, j] = ll.numpy()
marks[T] = res
for k, r in marks.items():
    best = r.max(1).argmax(0)
    bs = r.max(0).argmax(0)
    print(
        k,
        "phi argmax counts",
        np.bincount(best, minlength=len(phis)),
        "sigma argmax",
        np.bincount(bs, minlength=len(sig)),
    )
