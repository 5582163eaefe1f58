"""``virtual-platoon``: virtual-vehicle mapping (Uno et al. 1999; Milanes et al., T-ITS 2011).

Vehicles of both roads are mapped in the order they pass a control point ``range_m`` upstream of MP
on either road (:mod:`.sequence`), so each follows a projection ahead of it. Each ramp vehicle in
range is projected onto the through lane at its own distance to MP; the mainline vehicle mapped
right after it follows that projection as its leader, and the ramp vehicle follows the projection of
the mainline vehicle mapped right before it. Both keep the CAVs' W99 spacing CC0 + CC1 v to the
projection with the constant-time-gap law in speed form (:func:`.profile.follow_speed_mps`), within
the acceleration bounds of one step; a vehicle whose neighbour in the mapping is of its own road
follows it as its real leader, uncommanded. The ramp vehicle asks for its merge at MP; once it is on
the through lane it is a real leader, and both are handed back to SUMO. Commands brake at most at
:data:`.guards.COMMAND_DECEL_MPS2`; a follower that cannot stay behind its projection and passes
it swaps places with it in the mapping (the other then follows its projection), so nobody brakes
hard or stops for a projection.
"""

from __future__ import annotations

import math

from comc_sim.controllers.base import Facade
from comc_sim.controllers.pervehicle.profile import clamp_speed_mps, follow_speed_mps
from comc_sim.controllers.pervehicle.sequence import PROJECTION_MARGIN_M, Entry, SequenceController
from comc_sim.corridor.controller_specs import VirtualPlatoonSpec
from comc_sim.planner.inputs import PlannerParams


class VirtualPlatoonController(SequenceController):
    """Every vehicle follows the projection of its other-road predecessor (docs/strategies.md)."""

    name = "virtual-platoon"

    def __init__(self, spec: VirtualPlatoonSpec, params: PlannerParams) -> None:
        """The control point and the gap law's time constant of ``[virtual_platoon]``."""
        super().__init__(params, spec.range_m, spec.range_m)
        self.spec = spec
        self.followed = self.swaps = 0
        """Commands given to follow a projection (vehicle-steps); places swapped in the mapping."""

    def start(self, sim: Facade) -> None:
        """The control point must lie on both roads."""
        self.spec.check_corridor(sim.geometry())
        super().start(sim)

    def _virtual_leader(self, index: int, entry: Entry) -> Entry | None:
        """The other-road predecessor ``entry`` follows the projection of, if any."""
        if index == 0:
            return None
        prev = self.order[index - 1]
        if prev.stream == entry.stream:
            return None
        if prev.stream == "ramp" and (prev.done or not math.isnan(prev.merged_s)):
            return None  # merged (a real leader now), handed back or gone
        return prev

    def _command(self, sim: Facade, now: float, index: int, entry: Entry) -> float | None:
        leader = self._virtual_leader(index, entry)
        if leader is None:
            return None
        lead_x = sim.x_m(leader.veh)
        if not math.isfinite(lead_x):
            return None
        veh = entry.veh
        p, speed = self.params, sim.speed_mps(veh)
        gap = lead_x - sim.x_m(veh) - p.length
        if gap < -p.length:  # passed the projection: the other follows this one's from now on
            self.order[index - 1], self.order[index] = entry, leader
            self.swaps += 1
            return None
        bounds = self.bounds(sim, veh)
        lead_v, relax = sim.speed_mps(leader.veh), self.spec.gap_relax_s
        margin = p.cc0 + PROJECTION_MARGIN_M
        target = follow_speed_mps(gap, speed, lead_v, margin, p.cc1, relax, bounds.b_mps2)
        if target >= bounds.v_max_mps:
            return None  # the projection is no constraint: SUMO's own driving
        self.followed += 1
        return clamp_speed_mps(target, speed, self._dt_s, bounds)

    def _finished(self, sim: Facade, entry: Entry) -> bool:
        if entry.stream == "ramp":
            return not math.isnan(entry.merged_s)
        x = sim.x_m(entry.veh)
        return not math.isfinite(x) or x >= sim.geometry().acc_lane_m

    def _may_forget(self, entry: Entry) -> bool:
        """A done mainline vehicle stays while the ramp vehicle mapped after it still follows it."""
        if entry.stream == "ramp" or len(self.order) < 2:
            return True
        after = self.order[1]
        return after.stream == "main" or after.done

    def summary(self) -> dict[str, object]:
        """The base figures and the vehicle-steps spent following a projection."""
        return {**super().summary(), "projection_steps": self.followed, "mapping_swaps": self.swaps}
