"""Guards for the vehicles of a per-vehicle strategy's corridor: no creeping, no late braking in queues.

Every vehicle of the corridor (in the strategy's zones or not: a queue behind the merge may reach
back beyond them) that no other controller drives is watched every :data:`CREEP_PERIOD_S`: one
closing on a slow leader is capped at the speed from which it still keeps W99's following distance
(:data:`APPROACH_MPS`; the strategy's own commands take the cap too), one creeping up to a standing
leader is stopped (:data:`CREEP_GAP_M`; the strategy stops its commanded vehicles itself).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

from comc_sim.controllers.base import Facade
from comc_sim.controllers.pervehicle.profile import queue_speed_mps
from comc_sim.planner.inputs import PlannerParams

COMMAND_DECEL_MPS2 = 1.0
"""The hardest braking a command asks for (m/s^2): CoMC's facilitator's default. Commands braking at
the planner's b = 2.75 m/s^2 to follow a projection set off braking waves in which W99 followers ran
into each other (virtual-platoon, 2C, seed 1, 900 s: 15 collisions, all between uncommanded
mainline vehicles 330-400 m upstream of MP)."""

CREEP_PERIOD_S = 0.5
"""How often the corridor is checked for vehicles in queues (s)."""

CREEP_MPS = 1.0
"""A vehicle slower than this behind a standing leader ... (m/s)"""

CREEP_GAP_M = 0.5
"""... within CC0 plus this is stopped by a speed command of 0 until its leader moves off (m),
commanded or not. SUMO's W99 keeps creeping towards a standing leader below CC0 and at times
touches it: a ramp queue behind the merge counted such contacts (fifo-optimal, 2C, seed 1, 1800 s:
ramp.42 into ramp.41 at 0.3 m/s from 0.31 m; a commanded one, 1B, seed 10, main.397 into main.396
at 0.2 m/s). A CAV standing in a queue does not creep; CoMC's and ALINEA's queues are SUMO stops."""

APPROACH_MPS = 8.0
"""A vehicle slower than this closing on a leader slower than this (a queue) is capped
at the speed from which braking at :data:`COMMAND_DECEL_MPS2` keeps CC0 + CC1 v + :data:`CREEP_GAP_M`
to it, or stops there behind a standing one (:func:`.profile.queue_speed_mps`; each step braking at
most at b for it) (m/s). W99 approaches a slow leader at about 1 m/s^2 until the gap is down to
CC0 + CC1 v, and there brakes at 9 m/s^2: in queues on the mainline 400-1000 m upstream of MP, at
2.3 m/s from 3.6 m behind a standing leader (virtual-platoon, peak, seed 303, t = 4724.2 s) and at
2.4 m/s from 3.7 m behind one at 2.0 m/s (seed 305, t = 5448.5 s): the 3 emergency brakes of five
peak runs."""

APPROACH_RELEASE_MPS = 1.0
"""... until that speed is this much above its own (m/s)."""


class QueueGuard:
    """The creep stops and the queue caps of one run, and their counts."""

    def __init__(self, params: PlannerParams, dt_s: float) -> None:
        self.params = params
        self.dt_s = dt_s
        self.creep_held: set[str] = set()
        """Vehicles stopped behind a standing leader (:data:`CREEP_GAP_M`)."""
        self.approaching: set[str] = set()
        """Vehicles capped behind a slow leader (:data:`APPROACH_MPS`)."""
        self.creep_stops = 0
        self.approach_stops = 0
        self._next_s = 0.0

    def forget(self, veh: str) -> None:
        """A vehicle the strategy commands from now on: no creep stop (its commands stop it)."""
        self.creep_held.discard(veh)

    def left(self, veh: str) -> None:
        """A vehicle left, or SUMO began to teleport it (the runner gave it back to SUMO's driving)."""
        self.creep_held.discard(veh)
        self.approaching.discard(veh)

    def creeping(self, sim: Facade, veh: str) -> bool:
        """Whether ``veh`` is within CC0 + :data:`CREEP_GAP_M` of a leader slower than :data:`CREEP_MPS`."""
        found = sim.leader(veh)
        if found is None or found[1] >= self.params.cc0 + CREEP_GAP_M:
            return False
        return sim.speed_mps(found[0]) < CREEP_MPS

    def step(
        self,
        sim: Facade,
        now: float,
        commanded: Callable[[], set[str]],
        excluded: Callable[[str], bool],
        let_go: Callable[[str], None],
    ) -> None:
        """Cap the vehicles behind slow leaders; every :data:`CREEP_PERIOD_S`, look for new ones.

        ``commanded()``: the vehicles the strategy commands now (it caps them itself,
        :meth:`cap_command`); ``excluded``: another controller's (never commanded here);
        ``let_go(veh)``: a creep stop ended (the strategy may take the vehicle back).
        """
        self._cap_approaches(sim, commanded(), excluded)
        if now < self._next_s - 1e-9:
            return
        self._next_s = now + CREEP_PERIOD_S
        geo = sim.geometry()
        corridor = sim.lane_vehicles(0, -geo.upstream_m, geo.acc_lane_m + geo.downstream_m)
        vehicles = (*corridor, *sim.vehicles("ramp"))
        self._sweep(sim, vehicles, commanded(), excluded, let_go)

    def _sweep(
        self,
        sim: Facade,
        vehicles: Iterable[str],
        commanded: set[str],
        excluded: Callable[[str], bool],
        let_go: Callable[[str], None],
    ) -> None:
        """Cap the vehicles newly closing on a slow leader, stop the creeping, let go of those free.

        A strategy's commanded vehicles are capped too (:meth:`cap_command`): their commands only cap
        W99, which brakes for the real leader as it would without one; they are not creep-stopped
        (the strategy stops its own).
        """
        for veh in vehicles:
            if excluded(veh):  # another controller's (its commands stand)
                self.creep_held.discard(veh)
                continue
            if veh in self.approaching:
                continue
            held = veh in self.creep_held
            speed = sim.speed_mps(veh)
            if not held and CREEP_MPS <= speed < APPROACH_MPS:
                if self._queue_speed_mps(sim, veh, lookahead_s=CREEP_PERIOD_S) < speed:
                    self.approaching.add(veh)
                    self.approach_stops += 1
                continue
            if veh in commanded or (not held and speed >= CREEP_MPS):
                continue
            creeping = self.creeping(sim, veh)
            if creeping and not held:
                sim.set_safe_speed(veh, True)  # stopped at its decel at the most
                sim.set_speed(veh, 0.0)
                self.creep_held.add(veh)
                self.creep_stops += 1
            elif held and not creeping:
                sim.set_speed(veh, None)
                self.creep_held.discard(veh)
                let_go(veh)

    def _queue_speed_mps(self, sim: Facade, veh: str, lookahead_s: float = 0.0) -> float:
        """:func:`.profile.queue_speed_mps` behind the leader of ``veh``; infinite without a slow one."""
        found = sim.leader(veh)
        if found is None or sim.speed_mps(found[0]) >= APPROACH_MPS:
            return math.inf
        p, v, lead_v = self.params, sim.speed_mps(veh), sim.speed_mps(found[0])
        gap = found[1] - p.cc0 - CREEP_GAP_M - max(0.0, v - lead_v) * lookahead_s
        return queue_speed_mps(gap, lead_v, p.cc1, COMMAND_DECEL_MPS2)

    def _cap_approaches(self, sim: Facade, commanded: set[str], excluded: Callable[[str], bool]) -> None:
        """Command the vehicles capped behind a slow leader; let go of those whose leader left or sped up.

        One another controller took over in the meantime is dropped without a command.
        """
        self.approaching = {v for v in self.approaching if math.isfinite(sim.x_m(v)) and not excluded(v)}
        for veh in list(self.approaching):
            target = self._queue_speed_mps(sim, veh)
            if target > sim.speed_mps(veh) + APPROACH_RELEASE_MPS:  # W99's own speed is the lower
                self.approaching.discard(veh)
                if veh not in commanded:
                    sim.set_speed(veh, None)
            elif veh not in commanded:  # (the strategy caps its own: cap_command)
                sim.set_speed(veh, self._capped(sim, veh, target))

    def cap_command(self, sim: Facade, veh: str, speed_mps: float) -> float:
        """A strategy's command for ``veh``, capped if it is closing on a slow leader."""
        if veh not in self.approaching:
            return speed_mps
        return min(speed_mps, self._capped(sim, veh, self._queue_speed_mps(sim, veh)))

    def _capped(self, sim: Facade, veh: str, target_mps: float) -> float:
        """The queue speed, never braking harder than b for it (whatever the speed mode)."""
        return max(target_mps, sim.speed_mps(veh) - self.params.b * self.dt_s)
