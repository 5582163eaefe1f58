"""The ramp gate: no more ramp vehicles join CoMC's queue than the ramp has places for.

CoMC gives every ramp vehicle a stop at its queue place; a queue longer than the ramp between WP
and the braking distance from the ramp entry has no place to give (the facade refuses a hold off
the ramp). A re-planned WP further upstream, or demand above what the plan in force serves, can
fill the ramp: the gate then hides new ramp departures from CoMC (they drive as uncontrolled
vehicles do, behind the queue) and counts them (``adaptive_gated``).
"""

from __future__ import annotations

import math
from typing import Any, cast

from comc_sim.controllers.base import Facade
from comc_sim.controllers.comc import CoMCController

MARGIN_PLACES = 2
"""Places kept free at the back of the ramp (a vehicle entering must still brake for its stop)."""


def ramp_places(ctrl: CoMCController, ramp_m: float) -> int:
    """How many queue places fit between WP and the braking distance from the ramp entry."""
    room_m = ramp_m - ctrl.plan.braking_distance_m + ctrl.queue.place_x_m(0)
    return max(0, math.floor(room_m / ctrl.queue.spacing_m) - MARGIN_PLACES)


class RampGate:
    """A facade that forwards everything but hides ramp departures from CoMC while its queue is full."""

    def __init__(self, sim: Facade, ctrl: CoMCController) -> None:
        """``sim``: the real facade; ``ctrl``: the CoMC controller whose queue is watched."""
        self._sim = sim
        self._ctrl = ctrl
        self.gated: list[str] = []
        """Every ramp vehicle hidden from CoMC."""
        self._on_ramp: list[str] = []
        """Hidden vehicles still upstream of MP."""

    def __getattr__(self, name: str) -> Any:
        return getattr(self._sim, name)

    def departed(self) -> list[str]:
        """The departures of this step, without the ramp vehicles the queue has no place for.

        Once one is hidden, so are those after it until it has left the ramp: a queued vehicle never
        stands behind one that CoMC does not drive.
        """
        departed = self._sim.departed()
        if not departed:
            return departed
        places = ramp_places(self._ctrl, self._sim.geometry().ramp_m)
        queued = len(self._ctrl.queue.vehicles)
        if self._on_ramp:
            present = set(self._sim.vehicles("ramp"))
            self._on_ramp = [v for v in self._on_ramp if v in present and self._sim.x_m(v) < 0]
        out = []
        for veh in departed:
            if self._sim.stream(veh) == "ramp":
                if queued >= places or self._on_ramp:
                    self.gated.append(veh)
                    self._on_ramp.append(veh)
                    continue
                queued += 1
            out.append(veh)
        return out

    def facade(self) -> Facade:
        """The gate, typed as the facade CoMC is given."""
        return cast(Facade, self)
