"""Can the fixed observer's constants alone make it robust to the slow-channel share? (issue 16,
a negative result.) A coordinate search of builtin:observer's constants (factors 0.5, 2, 4, one
round) on 100 training spills of three machines (nominal, slow share x0.7, x1.3), maximising
mean + worst of the three; prints the three SDFs before and after.

    python bench/probe_observer_robust_constants.py
"""

from spill_hls.training.common import tune_threads

tune_threads()
from spill_hls.artifact import load_model  # noqa: E402
from spill_hls.controllers import HarmonicObserver  # noqa: E402
from spill_hls.sim import SpillConfig  # noqa: E402
from spill_hls.sim.sets import training_seeds  # noqa: E402
from spill_hls.training.evaluate import batch_sdf  # noqa: E402
from spill_hls.training.observer_tune import coordinate_search  # noqa: E402
from spill_hls.training.robustness import CASES  # noqa: E402
from spill_hls.training.spills import draw  # noqa: E402

base = SpillConfig()
seeds = training_seeds(100)
sets = [draw(seeds, CASES[i][1](base)) for i in (0, 4, 5)]


def scores(p):
    out = []
    for sp in sets:
        o = HarmonicObserver(base, p)
        o.strict = False
        out.append(float(batch_sdf(o, sp).mean()))
    return out


def score(p):
    s = scores(p)
    return sum(s) / 3 + min(s)  # mean + worst


P = load_model("builtin:observer").params
print("start", scores(P), flush=True)
best, val, h = coordinate_search(
    score,
    P,
    names=("release_std", "gate", "noise_scale", "noise_floor", "drift", "bias_std", "bias_drift", "nowcast"),
    factors=(0.5, 2.0, 4.0),
    rounds=1,
    log=lambda line: print(line, flush=True),
)
print("best", best, scores(best), flush=True)
