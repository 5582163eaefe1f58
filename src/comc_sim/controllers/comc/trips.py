"""The ramp vehicles' trip timestamps (:class:`delays.RampTrip`), recorded as the controller runs.

Queue, formation, release, MP and merge times come from what the controller does anyway; the two
ends of the measured section are found by reading a vehicle's position on the queue calls (twice a
second) only while it is near them: after its departure until it has entered the section, and after
it has been handed back until it has left it.
"""

from __future__ import annotations

import math

from comc_sim.controllers.base import Facade
from comc_sim.controllers.comc.delays import RampTrip, crossing
from comc_sim.controllers.comc.state import Member, MemberPhase
from comc_sim.corridor.network import CorridorGeometry


class TripLog:
    """Every ramp vehicle's :class:`RampTrip`, by vehicle id, in order of registration."""

    def __init__(self, border_m: float) -> None:
        """``border_m``: trip length left out of the measured section at each end (Section IV-B)."""
        self.border_m = border_m
        self.trips: dict[str, RampTrip] = {}
        self._entering: list[RampTrip] = []
        self._leaving: list[tuple[RampTrip, Member]] = []
        self.entry_x_m = math.nan
        self.exit_x_m = math.nan
        self._geo: CorridorGeometry | None = None

    def start(self, geometry: CorridorGeometry) -> None:
        """Place the section's ends on the ramp trip (relative to MP)."""
        self._geo = geometry
        self.entry_x_m = -geometry.ramp_m + self.border_m
        self.exit_x_m = geometry.acc_lane_m + geometry.downstream_m - self.border_m

    def ideal_s(self, x0_m: float, x1_m: float) -> float:
        """Ideal time of the ramp trip between two positions relative to MP (design speeds)."""
        if self._geo is None or not (math.isfinite(x0_m) and math.isfinite(x1_m)):
            return math.nan
        ramp_m = self._geo.ramp_m
        if x1_m < x0_m:
            return -self._geo.ideal_time_s("ramp", x1_m + ramp_m, x0_m + ramp_m)
        return self._geo.ideal_time_s("ramp", x0_m + ramp_m, x1_m + ramp_m)

    def register(self, veh: str, now_s: float) -> None:
        """A ramp vehicle entered the network (at the ramp's start)."""
        trip = RampTrip(veh, registered_s=now_s, last_x_m=-self._ramp_m(), last_read_s=now_s)
        self.trips[veh] = trip
        self._entering.append(trip)

    def stood(self, veh: str, now_s: float, x_m: float) -> None:
        """``veh`` was seen standing at a queue stop (the first time counts)."""
        trip = self.trips.get(veh)
        if trip is not None and math.isnan(trip.stood_s):
            trip.stood_s, trip.stood_x_m = now_s, x_m

    def formed(self, vehicles: list[str], now_s: float) -> None:
        """These vehicles stand as (part of) a formed platoon of n or more (the first time counts)."""
        for veh in vehicles:
            trip = self.trips.get(veh)
            if trip is not None and math.isnan(trip.formed_s):
                trip.formed_s = now_s

    def released(self, members: list[Member], cycle: int, release_s: float) -> None:
        """A platoon was released at F's passage of SC; its members are followed to the exit."""
        for m in members:
            trip = self.trips.get(m.veh)
            if trip is None:
                continue
            trip.cycle, trip.release_s, trip.x0_m = cycle, release_s, m.x0_m
            trip.last_x_m = math.nan  # the exit watch starts with a fresh read once it is handed back
            self._leaving.append((trip, m))

    def watch(self, sim: Facade, now_s: float) -> None:
        """Find the crossings of the section's ends (called on the queue calls)."""
        still: list[RampTrip] = []
        for trip in self._entering:
            if self._crossed(sim, now_s, trip, self.entry_x_m):
                trip.entry_s = trip.crossed_s
            elif trip.alive:
                still.append(trip)
        self._entering = still
        leaving: list[tuple[RampTrip, Member]] = []
        for trip, m in self._leaving:
            if math.isnan(trip.mp_s) and math.isfinite(m.mp_time_s):
                trip.mp_s = m.mp_time_s
            if m.phase is not MemberPhase.DONE:
                leaving.append((trip, m))
                continue
            trip.merge_s, trip.merge_x_m, trip.late = m.merge_s, m.merge_x_m, m.missed_gap
            if self._crossed(sim, now_s, trip, self.exit_x_m):
                trip.exit_s = trip.crossed_s
            elif trip.alive:
                leaving.append((trip, m))
        self._leaving = leaving

    def _crossed(self, sim: Facade, now_s: float, trip: RampTrip, at_m: float) -> bool:
        """Read ``trip``'s vehicle; True if it passed ``at_m`` since the last read (time in ``crossed_s``)."""
        x = sim.x_m(trip.veh)
        if math.isnan(x):  # left the network, or teleported: the crossing is lost
            trip.alive = False
            return False
        t = crossing(now_s, now_s - trip.last_read_s, trip.last_x_m, x, at_m)
        trip.last_x_m, trip.last_read_s = x, now_s
        if t is None:
            return False
        trip.crossed_s = t
        return True

    def _ramp_m(self) -> float:
        """The ramp's length (m)."""
        return self._geo.ramp_m if self._geo is not None else math.nan
