"""Steps 1-2, the ramp queue: registration, a stop of its own for every vehicle, the waiting count."""

from __future__ import annotations

import math
from collections.abc import Callable

from comc_sim.controllers.base import Facade, LaneChanges
from comc_sim.controllers.comc.anticipation import MoveUpFit, fit_move_ups, stand_time_s
from comc_sim.controllers.comc.state import Counters

STOPPED_MPS = 0.1
"""Speed under which a vehicle counts as standing (m/s)."""

QUEUE_MARGIN_M = 2.0
"""Extra net gap between queued vehicles beyond CC0 (m): their places are L + CC0 + 2 m apart. With
0.5 m, W99 vehicles braking onto the queue's tail needed an emergency brake about once in ten
900 s runs (2C, 1C); with 2 m none did in 28 runs (all six scenarios)."""

MOVE_UP_M = 0.3
"""A standing vehicle's stop is moved forward only by more than this (m), or onto its own place."""


COMPACT_TOLERANCE_M = math.inf
"""A standing vehicle counts with the one ahead only this much beyond one place spacing behind it
(m). With 0.5 m, vehicles stopping behind a queue still moving up were left out, and 1A-2B ramp
delays rose by 3-6 s (3 seeds x 3600 s): the release's feasibility check (no member planned to
start before the release, :func:`release.feasible`) keeps a platoon compact instead."""

PLACE_TOLERANCE_M = 0.01
"""A stop this close to a queue place is at that place (m)."""


def place_spacing_m(length_m: float, cc0_m: float) -> float:
    """Front-to-front distance of neighbouring queue places (m)."""
    return length_m + cc0_m + QUEUE_MARGIN_M


class RampQueue:
    """Registered ramp vehicles not yet released, downstream-first; vehicle k holds place k.

    Place 0 is WP, S metres upstream of MP (eq. 17); place k is k place spacings behind it. Each
    vehicle has a SUMO stop of its own, which SUMO brakes to at the vehicle's ``decel`` (= b).
    """

    def __init__(
        self,
        wait_x_m: float,
        spacing_m: float,
        counters: Counters,
        on_stand: Callable[[str, float, float], None] | None = None,
    ) -> None:
        """``wait_x_m``: WP relative to MP (negative); ``on_stand(veh, t, x)`` hears of a first standstill."""
        self.vehicles: list[str] = []
        self.reach_x_m = wait_x_m
        """The farthest stop from which the head counts as waiting (m from MP; WP unless widened)."""
        self._on_stand = on_stand
        self._stood: set[str] = set()
        self._moving: dict[str, tuple[float, float, int]] = {}
        """Vehicles moving up: (time of the command, distance m, queue index then)."""
        self.move_ups: list[tuple[float, int, float]] = []
        """Finished moves up (distance m, queue index, duration s) for :func:`fit_move_ups`; appended only."""
        self._fit: tuple[int, MoveUpFit | None] = (0, None)
        """The move-up fit and how many samples it was made from (refitted once a sample is added)."""
        self.spacing_m = spacing_m
        self._wait_x_m = wait_x_m
        self._counters = counters
        self._target: dict[str, float] = {}
        """Current stop of each queued vehicle (m, relative to MP)."""
        self._settled: set[str] = set()
        """Queued vehicles standing at the stop of their present place (nothing to do for them)."""
        self._overflowed: set[str] = set()
        """Vehicles whose first stop was behind the ramp's entry when they registered (``queue_overflow``)."""

    def place_x_m(self, k: int) -> float:
        """Front-bumper position of queue place k: WP, then one place spacing behind per place."""
        return self._wait_x_m - k * self.spacing_m

    def register(self, sim: Facade, veh: str, front_limit_m: float) -> None:
        """Step 1: a new ramp vehicle may not change lanes and gets a stop at its place."""
        sim.set_lane_changes(veh, LaneChanges.NONE)
        self.vehicles.append(veh)
        k = len(self.vehicles) - 1
        limit = front_limit_m if k == 0 else self._rear_limit(sim, self.vehicles[k - 1])
        self._stop_at(sim, veh, min(self.place_x_m(k), limit - self.spacing_m))

    def tidy(self, sim: Facade, front_limit_m: float, frozen: bool, hold_first: int = 0) -> None:
        """Move the queue up, one standing vehicle at a time, and retry refused stops.

        Queue vehicle k stops at its place k, but never closer than one place spacing behind where
        the vehicle ahead stands or will stop, whichever is further back; the head never closer
        than ``front_limit_m`` allows (the latest platoon's last member, until it starts). A stop
        is moved forward only while its vehicle stands (it resumes and drives to the new one), so
        no vehicle ever closes in on a standing one without a stop of its own, which SUMO brakes to
        at b (left to W99, a vehicle closing in on a standing queue needs an emergency brake now and
        then). A vehicle entering behind a long queue may be too close to brake for its stop: SUMO
        refuses it (``holds_refused``), the vehicle follows by car-following, and it is asked again
        here. While ``frozen`` (between appointment and release) nobody moves up: the platoon is
        the vehicles standing at F's passage of SC (a vehicle creeping to its new place then lagged
        its plan and failed). The first ``hold_first`` (a formed platoon held where it stands) do
        not move up either; those behind them do.
        """
        limit = front_limit_m
        for k, veh in enumerate(self.vehicles):
            place = self.place_x_m(k)
            current = self._target.get(veh)
            if current == place and veh in self._settled:
                limit = current  # stands at its final place: nothing to read or move
                continue
            if current is not None and veh not in self._stood and sim.is_stopped(veh):
                self._stood.add(veh)
                if self._on_stand is not None:
                    self._on_stand(veh, sim.time_s(), current)
            if veh in self._moving and sim.is_stopped(veh):
                t_move, dist, index = self._moving.pop(veh)
                self.move_ups.append((dist, index, sim.time_s() - t_move))
            target = min(place, limit - self.spacing_m)
            if current is None:
                self._stop_at(sim, veh, target)
            elif frozen or k < hold_first:
                pass  # who is released is decided at SC, from where they stand: nobody moves up now
            elif (target > current + MOVE_UP_M or target == place != current) and sim.is_stopped(veh):
                if sim.move_hold(veh, target):
                    self._moving[veh] = (sim.time_s(), target - current, k)
                    self._target[veh] = target
                else:
                    self._counters.holds_refused += 1
            limit = self._rear_limit(sim, veh)
            if self._target.get(veh) == place == limit and sim.is_stopped(veh):
                self._settled.add(veh)

    def waiting(self, sim: Facade) -> int:
        """Step 2: how many vehicles from the front of the queue stand waiting.

        None until the head stands at its stop at or ahead of ``reach_x_m`` (WP, place 0, where the
        plan's acceleration, eq. 16, starts; or, with a formed queue held, any stop from which a
        platoon of n can still make its planned arrival at MP); then the vehicles standing at their
        stops behind it (one whose stop SUMO refused and that only stands in the queue by
        car-following may start to creep at any time). They may stand off their places; each
        member's trajectory starts from where it stands. A platoon needs a CAV leader: with a
        human-driven head, none (it is let go alone, :meth:`release_human_head`).
        """
        if not self.vehicles:
            return 0
        if not self._head_at_wp(sim) or not sim.is_cav(self.vehicles[0]):
            return 0  # a platoon needs a CAV leader (a human-driven head is let go alone)
        count = 1
        ahead = self._target[self.vehicles[0]]
        for veh in self.vehicles[1:]:
            stop = self._target.get(veh)
            if stop is None or not self._compact(ahead, stop) or not sim.is_stopped(veh):
                break
            ahead = stop
            count += 1
        return count

    def release_human_head(self, sim: Facade) -> str | None:
        """A human-driven vehicle standing at WP at the queue's head: let it go (a green for it).

        It drives itself from there (the lane-change model's own merging); the queue moves up.
        """
        if not self.vehicles or sim.is_cav(self.vehicles[0]) or not self._head_at_wp(sim):
            return None
        (veh,) = self.pop_front(1)
        sim.release(veh)
        sim.set_lane_changes(veh, LaneChanges.DEFAULT)
        return veh

    def _head_at_wp(self, sim: Facade) -> bool:
        """Whether the queue's head stands at its stop at or ahead of ``reach_x_m``."""
        head = self.vehicles[0]
        stop = self._target.get(head)
        return stop is not None and stop >= self.reach_x_m - PLACE_TOLERANCE_M and sim.is_stopped(head)

    def _compact(self, ahead_stop_m: float, stop_m: float) -> bool:
        """Whether a stop is at most one place spacing (plus ``COMPACT_TOLERANCE_M``) behind the one ahead.

        A platoon is planned as a compact queue (:func:`release.plan_members`: each follower drives
        the leader's profile delayed); with a formed queue held where it stood, a vehicle could
        stand far behind the one ahead, and a platoon planned across that gap was handed to W99 on
        the ramp and collided (2B, strict, seed 2).
        """
        return ahead_stop_m - stop_m <= self.spacing_m + COMPACT_TOLERANCE_M

    def stand_times(
        self, sim: Facade, now_s: float, v_max_mps: float, accel_mps2: float, decel_mps2: float
    ) -> list[float]:
        """Predicted standing time of each queue vehicle, from the front, as far as predictable.

        A vehicle standing counts as standing now; one arriving at its stop, from its position and
        speed (:func:`anticipation.stand_time_s`). The list ends before the first vehicle that is
        neither: one whose stop SUMO refused, a head that would stand beyond ``reach_x_m``, or one
        moving up now whose move cannot be predicted yet. W99 starts a queue moving up one vehicle
        after the other, seconds later than a kinematic prediction from standstill (so predicted,
        one anticipated platoon in ten missed a member at F's passage of SC, 1A): a move up is
        predicted from the queue's own earlier ones instead (:func:`anticipation.fit_move_ups`).
        """
        out: list[float] = []
        if self.vehicles and not sim.is_cav(self.vehicles[0]):
            return out  # a human-driven head is let go alone: no platoon behind it to predict
        ahead = math.inf
        for k, veh in enumerate(self.vehicles):
            target = self._target.get(veh)
            if target is None or (k == 0 and target < self.reach_x_m - PLACE_TOLERANCE_M):
                break
            if k > 0 and not self._compact(ahead, target):
                break
            ahead = target
            if sim.is_stopped(veh):
                out.append(now_s)
                continue
            if veh in self._stood:  # moving up
                move = self._moving.get(veh)
                if move is None:
                    break
                fit = self._move_up_fit()  # made only when a move up is to be predicted
                if fit is None:
                    break
                out.append(max(now_s, move[0] + fit.duration_s(move[1], move[2])))
                continue
            x, v = sim.x_m(veh), sim.speed_mps(veh)
            out.append(stand_time_s(now_s, x, v, target, v_max_mps, accel_mps2, decel_mps2))
        return out

    def _move_up_fit(self) -> MoveUpFit | None:
        """The fit of the moves up so far, made again only once one more has finished."""
        if self._fit[0] != len(self.move_ups):
            self._fit = (len(self.move_ups), fit_move_ups(self.move_ups))
        return self._fit[1]

    def pop_front(self, count: int) -> list[str]:
        """Take the first ``count`` vehicles out of the queue (a released platoon)."""
        released, self.vehicles = self.vehicles[:count], self.vehicles[count:]
        for veh in released:
            self._target.pop(veh, None)
            self._settled.discard(veh)
            self._stood.discard(veh)
            self._moving.pop(veh, None)
            self._overflowed.discard(veh)
        return released

    def drop(self, veh: str) -> bool:
        """Forget a queued vehicle that has left (SUMO teleported it); False if it was not queued.

        The vehicles behind it move up into its place (:meth:`tidy`).
        """
        if veh not in self.vehicles:
            return False
        self.vehicles.remove(veh)
        for table in (self._target, self._moving):
            table.pop(veh, None)
        self._settled.clear()  # the places behind it have shifted: every one is checked again
        self._stood.discard(veh)
        self._overflowed.discard(veh)
        return True

    def _rear_limit(self, sim: Facade, veh: str) -> float:
        """Where the vehicle behind ``veh`` may stop up to (plus one place spacing).

        ``veh``'s stop while it drives to it or stands there; where it stands if it stands short of
        its stop, or has none.
        """
        stop = self._target.get(veh)
        if stop is None:
            return sim.x_m(veh)
        if sim.speed_mps(veh) < STOPPED_MPS:
            x = sim.x_m(veh)
            if x < stop - 0.5:
                return x
        return stop

    def _stop_at(self, sim: Facade, veh: str, target: float) -> None:
        """Give ``veh`` its first stop; a refusal is counted and retried by :meth:`tidy`.

        A place behind the ramp's entry (a queue longer than the ramp) is no stop: the vehicle is
        counted once (``queue_overflow``), follows the queue's tail by car-following, and gets its
        stop from :meth:`tidy` once the queue has moved up far enough for its place to be on the ramp.
        """
        if target <= -sim.geometry().ramp_m + PLACE_TOLERANCE_M:
            if veh not in self._overflowed:
                self._overflowed.add(veh)
                self._counters.queue_overflow += 1
            return
        if sim.hold(veh, target):
            self._target[veh] = target
        else:
            self._counters.holds_refused += 1

