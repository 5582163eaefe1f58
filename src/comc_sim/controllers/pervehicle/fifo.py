"""``fifo-optimal``: decentralised optimal merging after Rios-Torres & Malikopoulos (IEEE T-ITS 2017).

A control zone of length L before a merging zone of length S that starts at MP (on the through lane
and the acceleration lane). Vehicles cross the merging zone first-in, first-out by their arrival at
the control zone, all at one speed v_m. The source's roads have one speed and zones of one length;
here each road's zone is the same free-flow time long (the ramp's L, the mainline's L v_o / v_r), so
that first-in, first-out is the order of the free-flow arrivals at MP. Vehicle i's entry time
follows from its predecessor's: t_i = t_{i-1} + delta / v_m on the same road (delta = L_veh + CC0 +
CC1 v_m, the CAVs' W99 spacing at v_m), t_i = t_{i-1} + S / v_m from the other road (the predecessor
has left the merging zone), and never before the vehicle could arrive within its speed and
acceleration bounds.
Its energy-optimal unconstrained trajectory (minimum of the integral of u^2 / 2) is the cubic x(t)
through its (x, v) and (MP, v_m) at t_i, re-solved from the present state every step and driven by
speed commands; a time whose cubic breaks the speed or acceleration bounds is moved later until it
fits (:func:`.profile.schedule_s`). In the merging zone a vehicle holds v_m; a ramp vehicle asks for
its merge at MP, in its turn, and both are handed back to SUMO at the zone's end.
"""

from __future__ import annotations

import math

from comc_sim.controllers.base import Facade
from comc_sim.controllers.pervehicle.profile import (
    clamp_speed_mps,
    earliest_time_s,
    next_speed_mps,
    schedule_s,
)
from comc_sim.controllers.pervehicle.sequence import Entry, SequenceController
from comc_sim.corridor.controller_specs import FifoOptimalSpec
from comc_sim.planner.inputs import PlannerParams, kmh_to_mps


class FifoOptimalController(SequenceController):
    """First-in, first-out crossing times and the energy-optimal cubic to each (docs/strategies.md)."""

    name = "fifo-optimal"

    def __init__(self, spec: FifoOptimalSpec, params: PlannerParams) -> None:
        """The zones and v_m of ``[fifo_optimal]``; the CAVs' W99 spacing from the planner's parameters."""
        super().__init__(params, spec.control_zone_m, spec.control_zone_m * params.v_o / params.v_r)
        self.spec = spec
        self.v_m = kmh_to_mps(spec.merge_speed_kmh)
        self.same_road_s = (params.length + params.cc0 + params.cc1 * self.v_m) / self.v_m
        """delta / v_m: the headway behind a predecessor on the same road (s)."""
        self.other_road_s = spec.merge_zone_m / self.v_m
        """S / v_m: the headway behind a predecessor from the other road (s)."""
        self._last: Entry | None = None
        self.retimed = self.unfit = 0

    def start(self, sim: Facade) -> None:
        """The zones must fit the corridor."""
        self.spec.check_corridor(sim.geometry())
        super().start(sim)

    def _admit(self, sim: Facade, now: float, entry: Entry) -> None:
        prev = self._last
        after = -math.inf
        if prev is not None:
            after = prev.slot_s + (self.same_road_s if prev.stream == entry.stream else self.other_road_s)
        veh = entry.veh
        dist, speed = -sim.x_m(veh), sim.speed_mps(veh)
        slot, fits = schedule_s(now, dist, speed, self.v_m, after, self.bounds(sim, veh))
        constrained = max(now + earliest_time_s(dist, speed, self.v_m, self.bounds(sim, veh)), after)
        self.retimed += fits and slot > constrained + 1e-6
        self.unfit += not fits
        entry.slot_s, entry.fits = slot, fits
        self._last = entry

    def _command(self, sim: Facade, now: float, index: int, entry: Entry) -> float | None:
        veh = entry.veh
        x = sim.x_m(veh)
        if x >= 0:  # the merging zone at v_m
            return clamp_speed_mps(self.v_m, sim.speed_mps(veh), self._dt_s, self.bounds(sim, veh))
        left_s, bounds = entry.slot_s - now, self.bounds(sim, veh)
        return next_speed_mps(-x, sim.speed_mps(veh), self.v_m, left_s, self._dt_s, bounds)

    def _finished(self, sim: Facade, entry: Entry) -> bool:
        if sim.x_m(entry.veh) < self.spec.merge_zone_m:
            return False
        return entry.stream == "main" or not math.isnan(entry.merged_s)

    def summary(self) -> dict[str, object]:
        """The base figures and the schedule's: times moved later to fit, profiles that could not."""
        return {**super().summary(), "sequence_retimed": self.retimed, "sequence_unfit": self.unfit}
