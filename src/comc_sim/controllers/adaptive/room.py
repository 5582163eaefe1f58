"""The ramp's room: how many queue places a plan leaves between WP and the ramp entry.

Plans whose queue would not hold n + :data:`ROOM_BEYOND_N` places are not run (:func:`room_for`),
and a pending swap is called off when the queue nears the room (:func:`ramp_places`). A queue that
grows past it all the same stays CoMC's: a vehicle whose place is behind the ramp entry is held
once its place is on the ramp (``queue_overflow``, docs/controller.md). An earlier gate hid such
vehicles from CoMC instead; left to W99 behind the standing queue, they were what collided on the
peak (docs/adaptive.md).
"""

from __future__ import annotations

import math

from comc_sim.controllers.comc import CoMCController
from comc_sim.planner.plan import Plan

MARGIN_PLACES = 2
"""Places kept free at the back of the ramp (a vehicle entering must still brake for its stop)."""


ROOM_BEYOND_N = 7
"""Queue places beyond n a plan must leave on the ramp (the plan serves lambda only on average)."""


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
