"""The warm start (``[adaptive] warm_start``): CoMC on from the first step, for a prior demand.

Started off, the adaptive controller decides only after ``warmup_s + min_coverage_s`` of counts.
A warm start runs CoMC from the first step with the plan for the demand a time-of-day table gives
(the scenario's, over its first plan window), where the benefit table says CoMC pays there; the
loops take over from the first decision (docs/adaptive.md). Pure (no facade).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from comc_sim.controllers.adaptive.estimator import Estimate
from comc_sim.controllers.adaptive.trace import TraceRow
from comc_sim.planner.plan import Plan

NO_ESTIMATE = Estimate(math.nan, math.nan, math.nan, 0.0)
"""The estimates of the warm start's trace row: nothing has been counted yet."""


@dataclass(frozen=True)
class Prior:
    """The demand a warm start plans for before the loops have counted."""

    main_vph: float
    ramp_vph: float
    lane_shares: tuple[float, ...] = ()
    """On N lanes, the mainline's share of each lane, the merge lane first (empty: equal shares)."""


def warm_row(now_s: float, prior: Prior, plan: Plan, benefit_s: float) -> TraceRow:
    """The plan trace's row of a warm start: the prior's flows as inputs and demand, CoMC active."""
    flows = (prior.main_vph, prior.ramp_vph)
    return TraceRow(
        now_s, NO_ESTIMATE, NO_ESTIMATE, NO_ESTIMATE, NO_ESTIMATE, flows, flows, plan, plan,
        benefit_s, benefit_s, "active", False, 0.0,
    )  # fmt: skip


def active_time_s(rows: list[TraceRow], period_s: float, end_s: float, warm: bool) -> float:
    """How long CoMC was on, by the plan trace: each active decision's row counts its period.

    With ``warm``, the first row is the warm start's: it counts from the start to the period of the
    first decision (to ``end_s``, the last step, if there was none).
    """
    total = sum(period_s for row in rows if row.mode == "active")
    if warm and rows:
        first_s = rows[1].t_s - period_s if len(rows) > 1 else end_s
        total += first_s - rows[0].t_s - period_s
    return total
