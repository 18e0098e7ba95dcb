"""`--reuse-factor auto` (the default): per layer, the reuse factor that minimises DSPs while the
controller's estimated latency stays within a target (default AUTO_LATENCY_SHARE of the tick).

A reuse factor never changes a value (IR.md), so this is a search over the estimator alone: each
tunable layer's DSPs and cycles are estimated at every candidate factor (powers of two up to its
product count, and the count itself: one multiplier), then moves are taken greedily, the one that
saves the most DSPs per added cycle first, while the total stays within the target. Layers with a
factor of their own (`LayerName: ... ReuseFactor:`) and ops that choose their own (the float
observer's lanes) are left as they are; their latency counts against the target, and where it
alone exceeds the target the tunable layers get the target on top of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from spill_hls.convert.precision import HLSConfig
from spill_hls.estimate.estimate import layer_estimates
from spill_hls.ir import IR

#: The share of the tick auto may spend (issue 13: a 0.13 us GRU on 40 % of a part's DSPs was
#: the default before; 10 % of 100 us leaves the loop's other work its time).
AUTO_LATENCY_SHARE = 0.10


@dataclass
class ReuseChoice:
    """What auto chose: the target, the estimate it reached, and each layer's factor."""

    target_us: float
    latency_us: float
    dsp: int
    factors: dict[str, int]

    def record(self) -> dict[str, object]:
        """What ir.json's `source.reuse` keeps of the choice (for reading only)."""
        return {
            "auto": True,
            "latency_target_us": self.target_us,
            "latency_us": round(self.latency_us, 4),
            "dsp": self.dsp,
            "factors": dict(self.factors),
        }


def candidates(products: int) -> list[int]:
    """Reuse factors worth trying for `products` products: powers of two below it, and it."""
    out = [1 << k for k in range(max(1, math.ceil(math.log2(max(products, 1)))) + 1) if 1 << k < products]
    return sorted({*out, max(products, 1)})


def auto_reuse(ir: IR, cfg: HLSConfig) -> ReuseChoice | None:
    """Set the reuse factor of every layer auto may tune (in place); None if there is none."""
    tunable = [ly for ly in ir.layers if ly.TUNABLE and cfg.reuse_is_auto(ly.name)]
    if not tunable:
        return None
    period = ir.target.clock_period_ns
    target_us = cfg.latency_target_us or AUTO_LATENCY_SHARE * ir.target.tick_us
    table: dict[str, list[tuple[int, int, int]]] = {}  # layer -> [(factor, dsp, cycles)]
    for ly in tunable:
        rows = []
        for r in candidates(ly.products()):
            ly.reuse_factor = r
            (row,), _ = layer_estimates(ir, [ly])
            rows.append((r, row.dsp, row.cycles))
        table[ly.name] = rows
        ly.reuse_factor = 1
    est, io = layer_estimates(ir)
    names = set(table)
    fixed_cycles = io.cycles + sum(e.cycles for e in est if e.name not in names)
    budget = math.floor(target_us * 1000.0 / period)
    if fixed_cycles > budget:
        budget += fixed_cycles  # a float observer alone exceeds the target: the layers get it on top
        target_us = budget * period / 1000.0
    pick = {name: 0 for name in table}

    def total() -> int:
        return fixed_cycles + sum(table[n][i][2] for n, i in pick.items())

    while True:
        best: tuple[float, str, int] | None = None
        now = total()
        for name, i in pick.items():
            _, dsp0, cyc0 = table[name][i]
            for j in range(i + 1, len(table[name])):
                _, dsp1, cyc1 = table[name][j]
                saved, added = dsp0 - dsp1, cyc1 - cyc0
                if saved <= 0 or now + added > budget:
                    continue
                score = saved / max(added, 1)
                if best is None or score > best[0]:
                    best = (score, name, j)
        if best is None:
            break
        pick[best[1]] = best[2]
    for ly in tunable:
        ly.reuse_factor = table[ly.name][pick[ly.name]][0]
    est, io = layer_estimates(ir)
    cycles = io.cycles + sum(e.cycles for e in est)
    return ReuseChoice(
        target_us=target_us,
        latency_us=cycles * period / 1000.0,
        dsp=sum(e.dsp for e in est),
        factors={ly.name: ly.reuse_factor for ly in tunable},
    )
