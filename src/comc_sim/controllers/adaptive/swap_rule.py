"""Whether a new plan is worth a swap: the running plan's predicted delay at the new demand.

A swap costs a cycle (no new cycle begins until the running ones end, :mod:`.controller`), so the
running plan is kept while it stays feasible at the newly estimated demand (eq. 29's range of d
still holds it) and its delay, by the planner's own objective (1) at that demand, is within
``min_gain`` of the new optimum's.
"""

from __future__ import annotations

import math

from comc_sim.planner.inputs import SECONDS_PER_HOUR, PlannerParams
from comc_sim.planner.model import Model
from comc_sim.planner.plan import Plan, Variant

D_TOLERANCE_M = 1.0
"""The running d may lie this far outside the new demand's range of eq. (29) (m)."""

NEAR_FULL_PLACES = 3
"""A pending swap is called off when the queue is this close to filling the ramp (places)."""


def running_delay(
    plan: Plan, params: PlannerParams, main_vph: float, ramp_vph: float, variant: Variant
) -> float:
    """Objective (1) of the running (n, d, v_C) at another demand (veh s / h); inf where infeasible there."""
    model = Model(params, main_vph / SECONDS_PER_HOUR, ramp_vph / SECONDS_PER_HOUR, variant)
    lb, ub = model.d_bounds(float(plan.n), plan.v_c_mps)
    if not float(lb) - D_TOLERANCE_M <= plan.d_m <= float(ub) + D_TOLERANCE_M:
        return math.inf
    return float(model.objective(float(plan.n), plan.d_m, plan.v_c_mps))


def worth_swapping(running: Plan, new: Plan, params: PlannerParams, min_gain: float) -> bool:
    """Whether ``new`` (optimal at its demand) cuts the running plan's delay there by over ``min_gain``."""
    if not new.feasible:
        return False
    if (running.n, running.v_c_mps, running.d_m) == (new.n, new.v_c_mps, new.d_m):
        return False
    old = running_delay(running, params, new.main_vph, new.ramp_vph, new.variant)
    return old > (1.0 + min_gain) * new.delay_veh_s_per_h


def swap_called_off(new: Plan, running: Plan, queued: int, places: int) -> bool:
    """Whether a pending swap to ``new`` is called off, ``queued`` vehicles standing in ``places``.

    Waiting for the running cycles to end would overfill the ramp once the queue is within
    :data:`NEAR_FULL_PLACES` of its places; the running plan is kept then, unless ``new`` is for more
    ramp demand: that is the way out of a queue that grows because the running plan serves too
    little (2C seed 8: a swap from 450 to 504 veh/h called off at 540 s left the plan for 450
    veh/h on for 6000 s, and 77 vehicles waiting to enter at the end).
    """
    return new.ramp_vph <= running.ramp_vph and queued >= places - NEAR_FULL_PLACES
