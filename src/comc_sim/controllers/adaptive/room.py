"""The ramp's room: how many queue places a plan leaves between WP and the ramp entry.

Plans whose queue would not hold n + :data:`ROOM_BEYOND_N` places are not run (:func:`room_for`),
and a pending swap is called off when the queue nears the room (:func:`ramp_places`). A queue that
grows past it all the same stays CoMC's: a vehicle whose place is behind the ramp entry is held
once its place is on the ramp (``queue_overflow``, docs/controller.md). An earlier gate hid such
vehicles from CoMC instead; left to W99 behind the standing queue, they were what collided on the
peak (docs/adaptive.md).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

from comc_sim.controllers.comc import CoMCController
from comc_sim.controllers.comc.queue import place_spacing_m
from comc_sim.controllers.comc.replan import fits_corridor
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.planner.inputs import PlannerParams
from comc_sim.planner.plan import Plan, Variant

MARGIN_PLACES = 2
"""Places kept free at the back of the ramp (a vehicle entering must still brake for its stop)."""


ROOM_BEYOND_N = 7
"""Queue places beyond n a plan must leave on the ramp (the plan serves lambda only on average)."""

MAX_N_CAPS = 10
"""At most this many smaller caps on n are tried for a plan whose queue does not fit the ramp."""

RAMP_BACKOFF = (1.0, 0.95, 0.9, 0.85, 0.8)
"""Fractions of the estimated ramp rate a plan is tried for, in turn (:func:`plan_that_fits`)."""


def places_for(wait_position_m: float, braking_m: float, spacing_m: float, ramp_m: float) -> int:
    """Queue places between a WP and the braking distance from the ramp entry (some kept free)."""
    return max(0, math.floor((ramp_m - braking_m - wait_position_m) / spacing_m) - MARGIN_PLACES)


def room_for(plan: Plan, spacing_m: float, ramp_m: float) -> bool:
    """Whether ``plan``'s queue of n + :data:`ROOM_BEYOND_N` fits on the ramp."""
    places = places_for(plan.wait_position_m, plan.braking_distance_m, spacing_m, ramp_m)
    return places >= plan.n + ROOM_BEYOND_N


def ramp_places(ctrl: CoMCController, ramp_m: float) -> int:
    """How many queue places fit between WP and the braking distance from the ramp entry."""
    wait_m = -ctrl.queue.place_x_m(0)
    return places_for(wait_m, ctrl.plan.braking_distance_m, ctrl.queue.spacing_m, ramp_m)


def plan_that_fits(
    solve: Callable[[PlannerParams, float, float], Plan],
    params: PlannerParams,
    geo: CorridorGeometry,
    facilitator_decel_mps2: float,
    main_vph: float,
    ramp_vph: float,
    variant: Variant,
) -> Plan:
    """The optimum of ``solve`` whose queue fits the ramp (:func:`room_for`) and the corridor.

    n is capped until the queue fits; where no n fits (near the planner's largest ramp flow, eq.
    29), the plan is made for a ramp rate up to ``RAMP_BACKOFF`` lower: its platoons take the
    rest as extra members (``[comc] extra_members``). Infeasible if none fits.
    """
    if main_vph <= 0 or ramp_vph <= 0:  # a loop under a standing queue counts nobody
        return Plan(False, "no flow measured", variant, main_vph, ramp_vph)
    spacing_m = place_spacing_m(params.length, params.cc0)
    first: Plan | None = None
    for factor in RAMP_BACKOFF:
        capped = params
        plan = solve(capped, main_vph, ramp_vph * factor)
        first = first or plan
        for _ in range(MAX_N_CAPS):
            if not plan.feasible or room_for(plan, spacing_m, geo.ramp_m) or plan.n <= 1:
                break
            capped = dataclasses.replace(capped, max_platoon_size=plan.n - 1)
            plan = solve(capped, main_vph, ramp_vph * factor)
        reason = fits_corridor(plan, geo, facilitator_decel_mps2) if plan.feasible else "-"
        if not reason and room_for(plan, spacing_m, geo.ramp_m):
            return plan
    assert first is not None
    why = first.reason or f"no plan's queue of n and {ROOM_BEYOND_N} more fits behind WP"
    return Plan(False, why, first.variant, first.main_vph, first.ramp_vph)
