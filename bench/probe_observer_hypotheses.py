"""Design probes of the self-calibrating observer (issue 16): builtin:observer's constants with a
set of machine hypotheses, on N *training* spills of some robustness cases.

    python bench/probe_observer_hypotheses.py N 'HYPOTHESES_JSON' [CASES] [PARAM_CHANGES_JSON]

N: training spills; HYPOTHESES_JSON: ObserverHypotheses fields, e.g.
'{"latency":[0,1],"slow_fraction":[0.7,1.0,1.3],"machine_temper":0.03}'; CASES: comma-separated
indices into spill_hls.training.robustness.CASES (default all); PARAM_CHANGES_JSON: changes to
the ObserverParams, e.g. '{"bank":5}'. Prints the mean SDF per case and its wall time. The figures
of bench/results/observer.md's "self-calibrating observer" section came from this script.
"""

import json
import sys
import time

from spill_hls.training.common import tune_threads

tune_threads()
from spill_hls.artifact import load_model  # noqa: E402
from spill_hls.controllers import HarmonicObserver  # noqa: E402
from spill_hls.controllers.observer import ObserverHypotheses  # noqa: E402
from spill_hls.sim import SpillConfig  # noqa: E402
from spill_hls.sim.sets import training_seeds  # noqa: E402
from spill_hls.training.evaluate import batch_sdf  # noqa: E402
from spill_hls.training.robustness import CASES  # noqa: E402
from spill_hls.training.spills import draw  # noqa: E402

n = int(sys.argv[1])
hyp = json.loads(sys.argv[2])
cases = sys.argv[3].split(",") if len(sys.argv) > 3 else None
params = load_model("builtin:observer").params
if len(sys.argv) > 4:
    params = params.replace(**json.loads(sys.argv[4]))
base = SpillConfig()
seeds = training_seeds(n)
obs = HarmonicObserver(base, params, hypotheses=ObserverHypotheses(**hyp))
obs.strict = False
print(obs.summary())
for i, (label, ch) in enumerate(CASES):
    if cases and str(i) not in cases:
        continue
    sp = draw(seeds, ch(base))
    t = time.perf_counter()
    v = float(batch_sdf(obs, sp).mean())
    print(f"{label}: {v:.4f} ({time.perf_counter() - t:.0f}s)", flush=True)
