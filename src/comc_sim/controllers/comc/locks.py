"""Lane locks: vehicles whose own lane changes CoMC has suspended on a multi-lane freeway, and why.

A vehicle may be held for several reasons at once (F, the protected gap, the lane discipline, a
courtesy request); its own lane changes come back when the last is dropped (:mod:`.lanes`).
"""

from __future__ import annotations

import math

from comc_sim.controllers.base import Facade, LaneChanges


class LaneLocks:
    """Vehicles whose own lane changes the controller has suspended, and why (one or more reasons)."""

    def __init__(self) -> None:
        self._why: dict[str, set[str]] = {}

    def lock(self, sim: Facade, veh: str, why: str) -> None:
        """Suspend ``veh``'s own lane changes for reason ``why`` (requests are made courteously)."""
        reasons = self._why.setdefault(veh, set())
        if not reasons:
            sim.set_lane_changes(veh, LaneChanges.COURTEOUS)
        reasons.add(why)

    def unlock(self, sim: Facade, veh: str, why: str) -> None:
        """Drop reason ``why``; with none left, the vehicle's own lane changes are back."""
        reasons = self._why.get(veh)
        if reasons is None or why not in reasons:
            return
        reasons.discard(why)
        if not reasons:
            del self._why[veh]
            sim.set_lane_changes(veh, LaneChanges.DEFAULT)

    def forget(self, veh: str) -> None:
        """The vehicle has left: nothing to give back."""
        self._why.pop(veh, None)

    def release(self, sim: Facade, veh: str, why: str) -> None:
        """:meth:`unlock`, or :meth:`forget` a vehicle gone from the network (SUMO refuses commands to it)."""
        if math.isnan(sim.x_m(veh)):
            self.forget(veh)
        else:
            self.unlock(sim, veh, why)

    def release_everyone(self, sim: Facade) -> None:
        """Every vehicle held, for any reason, gets its own lane changes back (one gone is forgotten)."""
        for veh in list(self._why):
            del self._why[veh]
            if not math.isnan(sim.x_m(veh)):
                sim.set_lane_changes(veh, LaneChanges.DEFAULT)

    def locked(self, veh: str, why: str) -> bool:
        """Whether ``veh`` is locked for reason ``why``."""
        return why in self._why.get(veh, ())
