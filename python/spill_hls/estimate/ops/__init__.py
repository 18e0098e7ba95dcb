"""The estimator's rules, one module per op named after it: `estimate(c, ly)` costs spill-hls's
kernel of the op, `hls4ml(c, ly, strategy)` (where hls4ml has the layer) hls4ml's, and
`UNCALIBRATED` (where set) says why the rule has no measured error band. RULES is found, not listed.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from spill_hls.estimate.primitives import Ctx, LayerEstimate


@dataclass(frozen=True)
class Rule:
    """How the estimator costs one op."""

    estimate: Callable[[Ctx, Any], LayerEstimate]
    hls4ml: Callable[[Ctx, Any, str], LayerEstimate] | None = None
    uncalibrated: str | None = None


def _discover() -> dict[str, Rule]:
    found = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        m = importlib.import_module(f"{__name__}.{info.name}")
        found[info.name] = Rule(m.estimate, getattr(m, "hls4ml", None), getattr(m, "UNCALIBRATED", None))
    return found


#: {op name: its rules}.
RULES: dict[str, Rule] = _discover()
