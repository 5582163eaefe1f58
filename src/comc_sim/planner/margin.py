"""A service margin: a plan made for more ramp demand than arrives, so that its cycles can catch up.

The optimum serves the ramp at exactly its arrival rate: I = n / lambda (eq. 21) with constraint b
binding, I = T_sw. As a queue, its utilisation is one, and a queue at utilisation one never makes up
lost service. A cycle called off, or a gap that takes fewer than n, leaves its vehicles waiting
for good, and near capacity the queue backs up past the ramp's entry (docs/controller.md).

A plan made for (1 + m) lambda has cycles that can serve that much. The vehicles still arrive at
lambda, so n of them gather in n / lambda, more than the plan's T_sw. The spare time, a fraction
m / (1 + m) of each cycle, is what a backlog is served from. The margin buys this with a larger
platoon or a lower v_C. The total delay of eq. (1) at the demand itself is therefore higher than the
optimum's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol, TypeVar

MARGIN_STEP = 0.01
"""Where the asked-for margin has no feasible plan, smaller margins are tried, this much smaller each."""


class _Feasible(Protocol):
    @property
    def feasible(self) -> bool: ...


P = TypeVar("P", bound=_Feasible)


def with_service_margin(plan_of: Callable[[float], P], ramp_vph: float, margin: float) -> tuple[P, float]:
    """``plan_of(ramp)`` for ramp = (1 + m) ``ramp_vph``, and m itself.

    m is ``margin``, or else the largest margin below it, in steps of :data:`MARGIN_STEP`, whose plan
    is feasible. With no margin, or none feasible, the result is the plan for ``ramp_vph`` itself
    (feasible or not) and 0.
    """
    steps = math.ceil(margin / MARGIN_STEP - 1e-9)
    for k in range(steps, 0, -1):
        m = margin if k == steps else k * MARGIN_STEP
        plan = plan_of(ramp_vph * (1.0 + m))
        if plan.feasible:
            return plan, m
    return plan_of(ramp_vph), 0.0
