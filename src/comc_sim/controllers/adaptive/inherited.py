"""The ramp vehicles adaptive CoMC inherits when it switches on: no facilitator before they have merged.

While CoMC is off, SUMO's merging (or the off mode's strategy, from its control points on) drives
the ramp. The ramp vehicles between the ramp's entry and the acceleration lane's end at a switch-on
are no platoon's and no queue's: CoMC registers the vehicles entering from then on. A platoon
released beside them would meet them: on three lanes, where the base's merge had broken down, a
vehicle left standing 212 m down the acceleration lane changed into the merge lane ahead of the first
platoon's member, which ran into it (3L-2C, seed 10, t = 264.4 s). So CoMC appoints no facilitator
until every inherited vehicle has left the ramp and the acceleration lane, as it waits for the off
mode's own vehicles (:meth:`.off_mode.OffMode.gate`). A vehicle that entered in the step of the
switch-on is CoMC's from its first step on (its queue registers every vehicle entering the ramp):
it stops being inherited once CoMC owns it, or the gate would wait for a vehicle held at CoMC's
own waiting position (the peak, seed 6: ramp.342, 4200 s without a facilitator).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from comc_sim.controllers.base import Facade


class InheritedRamp:
    """The ramp vehicles no controller drives at a switch-on, until they have merged or left."""

    def __init__(self) -> None:
        self.vehicles: set[str] = set()
        self.inherited = 0
        """Vehicles inherited over the run (each switch-on's)."""
        self.waits = 0
        """Decision steps in which CoMC would have appointed but waited for inherited vehicles."""

    def seize(self, sim: Facade, owned: Callable[[str], bool]) -> None:
        """CoMC switches on: note the ramp vehicles not yet merged that ``owned`` says are not CoMC's."""
        found = {veh for veh in sim.vehicles("ramp") if not owned(veh) and _unmerged(sim, veh)}
        self.inherited += len(found - self.vehicles)
        self.vehicles |= found

    def gate(self, sim: Facade, appointing: bool, owned: Callable[[str], bool]) -> bool:
        """Whether CoMC may appoint now: False while an inherited vehicle not ``owned`` has not merged."""
        if self.vehicles:
            self.vehicles = {veh for veh in self.vehicles if not owned(veh) and _unmerged(sim, veh)}
        if not self.vehicles:
            return appointing
        self.waits += appointing
        return False

    def summary(self) -> dict[str, int]:
        """``summary.json``'s counts."""
        return {"adaptive_inherited": self.inherited, "adaptive_inherited_waits": self.waits}


def _unmerged(sim: Facade, veh: str) -> bool:
    """Whether ``veh`` is on the ramp or the acceleration lane (not once it has merged or left)."""
    x = sim.x_m(veh)
    return math.isfinite(x) and (x < 0 or sim.on_acceleration_lane(veh))
