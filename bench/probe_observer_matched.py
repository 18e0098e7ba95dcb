"""The fixed observer beside the observer *built for* the changed machine (a ceiling for any
self-calibration of that parameter), on the first 200 evaluation spills of some robustness cases.

    python bench/probe_observer_matched.py

"fixed": builtin:observer's defaults (ObserverParams()) for the nominal SpillConfig; "matched":
the same constants for the case's SpillConfig.
"""

import time

from spill_hls.training.common import tune_threads

tune_threads()
from spill_hls.controllers import HarmonicObserver  # noqa: E402
from spill_hls.sim import SpillConfig  # noqa: E402
from spill_hls.sim.sets import evaluation_seeds  # noqa: E402
from spill_hls.training.evaluate import batch_sdf  # noqa: E402
from spill_hls.training.robustness import CASES  # noqa: E402
from spill_hls.training.spills import draw  # noqa: E402

base = SpillConfig()
seeds = evaluation_seeds(200)
for label, ch in CASES:
    if label.startswith(("screening", "slow transit time", "mains")):
        continue
    cfg = ch(base)
    sp = draw(seeds, cfg)
    t = time.perf_counter()
    obs = HarmonicObserver(base)
    obs.strict = False
    fixed = float(batch_sdf(obs, sp).mean())
    m = float(batch_sdf(HarmonicObserver(cfg), sp).mean())
    print(f"{label}: fixed {fixed:.4f} matched {m:.4f} ({time.perf_counter() - t:.0f}s)", flush=True)
