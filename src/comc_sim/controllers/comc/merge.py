"""Step 5 on the acceleration lane: changes into the created gap, and the late merge at the lane's end."""

from __future__ import annotations

import math
from collections.abc import Iterator

from comc_sim.controllers.base import Facade, LaneChanges
from comc_sim.controllers.comc.guards import (
    CHAIN_CLOSING_MPS,
    COLUMN_MAX,
    LEADER_BRAKING_MPS2,
    column_travel_m,
    merge_gap_ahead_m,
    merge_gap_m,
    stop_behind_gap_m,
)
from comc_sim.controllers.comc.state import Counters, Member, MemberPhase
from comc_sim.planner.inputs import PlannerParams
from comc_sim.planner.model import Plan

MERGE_GIVE_UP_BEFORE_END_M = 20.0
"""A member still on the acceleration lane when only its braking distance plus this is left to the
lane's end has missed the created gap (m)."""

SLOW_MPS = 3.0
"""A member on the acceleration lane misses the gap at once when the through-lane vehicle beside it
is slower than v_C by this (m/s)."""

LANE_END_MARGIN_M = 1.0
"""A late-merging member waiting for a gap stands this far before the end of the acceleration lane (m)."""

Neighbours = tuple[tuple[str, float] | None, tuple[str, float] | None]
"""(leader, follower) on the through lane, each (id, net gap m) or None."""


def to_safe_speed(sim: Facade, m: Member) -> None:
    """Give a member SUMO's safe car-following back (once)."""
    if not m.safe_speed:
        m.safe_speed = True
        sim.set_safe_speed(m.veh, True)


SAME_STEP_NEAR_M = 100.0
"""Members this close (m) do not change lanes in the same decision step: more than the gaps ahead
and behind a change needs (:func:`guards.merge_gap_m`: under 45 m at the corridor's speeds)."""


class Merging:
    """Members' changes to the through lane; stops near the lane's end for those that missed the gap."""

    def __init__(
        self, plan: Plan, params: PlannerParams, spacing_m: float, dt_s: float, counters: Counters
    ) -> None:
        """``spacing_m``: front-to-front distance of neighbouring stops; ``dt_s``: the decision step."""
        self.plan = plan
        self.params = params
        self.spacing_m = spacing_m
        self.dt_s = dt_s
        self._counters = counters
        self.hold_lane = False
        """More than one lane: a merged member keeps the merge lane until EM (no change of its own)."""
        self.mixed = False
        """Whether a human-driven vehicle has entered the corridor (set by the controller)."""
        self._last_request = (-math.inf, math.nan)
        """When and where (m from MP) a member last asked to change lanes (see :meth:`_gap_free`)."""
        self._end_holds: dict[str, float] = {}
        """Stops of late-merging members near the end of the acceleration lane (m from MP)."""
        self._late_x: dict[str, float] = {}
        """Late-merging members still on the acceleration lane, and where they are (m from MP)."""

    @property
    def late_pending(self) -> bool:
        """Whether a member that missed its gap is still on the acceleration lane, waiting to merge."""
        return bool(self._late_x)

    def merge(self, sim: Facade, m: Member, front: bool = True) -> None:
        """On the acceleration lane: change lanes into a free gap, still holding v_C.

        Free: enough net gap (:func:`guards.merge_gap_m`) to the vehicle ahead and to the one behind
        on the through lane; in the created gap, as planned, that is always the case. A member that
        has found none when only its braking distance plus ``MERGE_GIVE_UP_BEFORE_END_M`` is left,
        or that finds the through lane beside it congested, has missed the gap: it gets a stop near
        the lane's end (:meth:`_hold_at_lane_end`) and goes on looking for a free gap
        (:meth:`merge_late`).

        Members miss the gap front first: one with a member of its platoon ahead of it still on
        the acceleration lane looking for the gap (not ``front``) goes on looking. The stops near
        the lane's end are taken one behind the other in the order members miss, so that order
        must be the lane's. The congestion rule is not in lane order (each member looks at the
        through-lane vehicle beside it): ramp.466 missed beside one at 24.36 m/s (v_C - 3 = 24.74)
        while 464 and 465 ahead of it, beside faster ones, were still looking; it took the first
        stop, they got stops behind it, and it ran into 465 standing at its stop (2A, seed 2,
        t = 6022.7-6034.2 s, with the ramp shedding rule of :meth:`.PlatoonDriver._shed`).
        """
        if not m.merge_lane_changes_set:
            m.merge_lane_changes_set = True
            sim.set_lane_changes(m.veh, LaneChanges.COMMANDED)
        if not sim.on_acceleration_lane(m.veh):
            if m.merge_requested:  # the change has happened
                m.merge_x_m, m.merge_s = m.x_est_m, sim.time_s()
                m.phase = MemberPhase.MERGED
                sim.set_lane_changes(m.veh, LaneChanges.COURTEOUS if self.hold_lane else LaneChanges.DEFAULT)
            return  # still on the ramp
        v = sim.speed_mps(m.veh)
        to_end = sim.geometry().acc_lane_m - m.x_est_m
        neighbours = sim.through_lane_neighbours(m.veh)
        ahead = neighbours[0]
        congested = (
            ahead is not None and ahead[1] < to_end and sim.speed_mps(ahead[0]) < self.plan.v_c_mps - SLOW_MPS
        )
        # the stop it would get (behind those already waiting there), not the lane's end: a member
        # giving up against the lane's end could no longer brake for a stop behind another one at
        # b, had none, and W99 rear-ended the one standing ahead (2C, seed 5, t = 3920 s)
        to_stop = self._next_end_hold_m(sim) - m.x_est_m
        if front and (congested or to_stop < v**2 / (2 * self.params.b) + MERGE_GIVE_UP_BEFORE_END_M):
            # Missed: a stop of its own near the lane's end (SUMO brakes it there at b), and a merge
            # later into whatever free gap comes by. A congested through lane makes the member miss
            # at once, while it can still brake for a stop behind the ones already taken.
            m.phase, m.missed_gap = MemberPhase.LATE_MERGE, True
            self._late_x[m.veh] = m.x_est_m
            to_safe_speed(sim, m)
            sim.set_speed(m.veh, None)
            self._hold_at_lane_end(sim, m)
            return
        if self._gap_free(sim, m, v, neighbours):
            self._request_change(sim, m)

    def merge_late(self, sim: Facade, m: Member) -> None:
        """A member that missed the gap: safe car-following, its stop at the lane's end, a free gap.

        Late mergers change lanes front first: one behind another still waiting on the
        acceleration lane waits too. Else the one ahead, starting from its stop, could change into
        the through lane just ahead of one that had changed a moment before and was still crawling:
        that one could then not accelerate away from the stream closing in behind it, as its own
        merge rule assumed (2200 + 300 veh/h, seed 302, t = 1640 s: five late mergers changed one
        in front of the other within a second, and the next platoon ran into them at 26 m/s).
        """
        if m.veh not in self._end_holds and not m.stop_dropped and sim.on_acceleration_lane(m.veh):
            self._hold_at_lane_end(sim, m, count=False)  # refused before (too close to brake): again
        if not sim.on_acceleration_lane(m.veh):
            self._late_x.pop(m.veh, None)
            if m.x_est_m >= 0 and m.merge_requested:
                m.merge_x_m, m.merge_s = m.x_est_m, sim.time_s()
                sim.set_lane_changes(m.veh, LaneChanges.DEFAULT)
                sim.set_speed(m.veh, None)
                m.phase = MemberPhase.DONE
                self._end_holds.pop(m.veh, None)
            return
        self._late_x[m.veh] = m.x_est_m
        front = all(x <= m.x_est_m for veh, x in self._late_x.items() if veh != m.veh)
        if front and self._gap_free(sim, m, sim.speed_mps(m.veh), sim.through_lane_neighbours(m.veh)):
            sim.release(m.veh)  # drop or leave its stop, for this step's change
            m.stop_dropped = True
            self._request_change(sim, m)
        elif m.stop_dropped and m.veh in self._end_holds:
            m.stop_dropped = not sim.hold(m.veh, self._end_holds[m.veh])  # the change did not happen

    def lost(self, m: Member) -> None:
        """A member SUMO teleported: out of control, its stop at the lane's end is free again."""
        m.phase, m.missed_gap = MemberPhase.DONE, True
        self._end_holds.pop(m.veh, None)
        self._late_x.pop(m.veh, None)

    def _hold_at_lane_end(self, sim: Facade, m: Member, count: bool = True) -> None:
        """Give a member that missed the gap a stop of its own near the end of the acceleration lane.

        The first stands 1 m before the end, the next one place spacing behind the rearmost stop
        still taken: W99 alone, closing in on a standing vehicle, keeps its speed once inside CC0 +
        CC1 v (SUMO's MSCFModel_W99 sets no deceleration when the leader stands) and collided
        with members already waiting there (2A, seed 1: 52 collisions in one run).
        """
        place = self._next_end_hold_m(sim)
        if place > m.x_est_m and sim.hold(m.veh, place):
            self._end_holds[m.veh] = place
        elif count:
            self._counters.holds_refused += 1

    def _next_end_hold_m(self, sim: Facade) -> float:
        """Where the next member missing the gap would stop (m from MP).

        1 m before the lane's end, or one place spacing behind the rearmost stop still taken there.
        """
        end = sim.geometry().acc_lane_m - LANE_END_MARGIN_M
        return min([end + self.spacing_m, *self._end_holds.values()]) - self.spacing_m

    def _request_change(self, sim: Facade, m: Member) -> None:
        """Ask for the change to the through lane for one step only.

        So SUMO never carries out an old request into a gap that has closed since.
        """
        sim.change_lane(m.veh, 1, self.dt_s)
        m.merge_requested = True
        self._last_request = (sim.time_s(), m.x_est_m)

    def _gap_free(self, sim: Facade, m: Member, v: float, neighbours: Neighbours) -> bool:
        """Whether the through lane has a free gap beside the member now (``neighbours`` read now).

        A member behind a slower through-lane vehicle matches its speed (in W99's safe mode), so
        the gap ahead can open.
        """
        ahead, behind = neighbours
        t_last, x_last = self._last_request
        if sim.time_s() - t_last < 0.5 * self.dt_s and abs(m.x_est_m - x_last) < SAME_STEP_NEAR_M:
            # another member near it changes lanes in this step: the neighbours read here do not
            # show it yet (two members changing at once into a braking stream, 2B, 80 % CAVs, seed
            # 1, t = 378 s). Only near: late mergers retrying every step at the lane's end blocked
            # every member of the next platoons at MP, which then missed the gap one after the
            # other (2C, seed 7: 96 late merges and 4 emergency brakes on the acceleration lane).
            return False
        if ahead is not None:
            ahead_speed = sim.speed_mps(ahead[0])
            # In mixed traffic (once a human-driven vehicle has entered: a CAV braking behind a
            # human-driven jam wave brakes as hard), more rules, here and for the gap behind below
            # (docs/mixed-traffic.md). Among CAVs only they cost: at 100 % CAVs they made whole
            # platoons miss the gap (2C, seed 7: 96 late merges against 11, 4 emergency brakes on
            # the acceleration lane against none).
            if ahead_speed < self.plan.v_c_mps - CHAIN_CLOSING_MPS and not (
                self.mixed and m.phase is MemberPhase.LATE_MERGE
            ):
                # Every vehicle of the chain holds exactly v_C (that is what makes it safe without
                # W99's safe speed): a member that must be slower is handed back to W99 first. A
                # member merging late in mixed traffic drives to its stop instead: slowed to a jam's
                # speed short of it, the members behind, braking for their own stops further on,
                # ran into it (2B, 80 % CAVs, seed 1, t = 387 s).
                to_safe_speed(sim, m)
                sim.set_speed(m.veh, ahead_speed)
            gap_m = merge_gap_ahead_m if self.mixed else merge_gap_m
            if ahead[1] < gap_m(v, ahead_speed, m.missed_gap, self.params):
                return False
            if self.mixed and sim.acceleration_mps2(ahead[0]) < -LEADER_BRAKING_MPS2:
                return False  # a braking leader: the gap shrinks faster than the rules above assume
        if self.mixed and behind is not None:
            follower_mps = sim.speed_mps(behind[0])
            if follower_mps > v + CHAIN_CLOSING_MPS and sim.acceleration_mps2(m.veh) < -LEADER_BRAKING_MPS2:
                return False  # braking itself, in front of a faster follower
            # The follower sheds, at b alone, the closing speed to the slower of the member and its
            # new leader: the member does not accelerate away (the 2 b of merge_gap_m), it slows to
            # its leader. A late-merging CAV changed at 7 against 24 m/s with 85 m in front of F,
            # behind a human-driven jam wave at 4 m/s, and F (W99, decel b) hit it at 5.3 m/s (2B,
            # 40 % CAVs, seed 2, t = 2222 s); one changed at 16 m/s 43 m in front of F at 20 m/s and
            # 44 m behind a vehicle at 4.4 m/s, and F hit it at 2.4 m/s (2B, 80 %, seed 1, t = 393 s).
            slowest_mps = v if ahead is None else min(v, sim.speed_mps(ahead[0]))
            return behind[1] >= merge_gap_ahead_m(follower_mps, slowest_mps, m.missed_gap, self.params)
        if behind is None:
            return True
        behind_mps = sim.speed_mps(behind[0])
        # free to accelerate away from the follower only if nothing slower than it is ahead
        free = ahead is None or sim.speed_mps(ahead[0]) >= behind_mps
        if behind[1] < merge_gap_m(behind_mps, v, m.missed_gap, self.params, free):
            return False
        if not m.missed_gap or ahead is None:
            return True
        # a late merger behind a column that may stand: the follower must stop behind it where the
        # column stops it (guards.stop_behind_gap_m; adaptive peak, seed 8, t = 4613 s)
        travel_m = column_travel_m(_column(sim, ahead), self.params)
        return behind[1] >= stop_behind_gap_m(behind_mps, travel_m, self.params)


def _column(sim: Facade, first: tuple[str, float]) -> Iterator[tuple[float, float]]:
    """(net gap m, speed m/s) of the vehicles ahead on the through lane from ``first``, read lazily."""
    veh, gap_m = first
    for _ in range(COLUMN_MAX):
        yield gap_m, sim.speed_mps(veh)
        found = sim.leader(veh)
        if found is None:
            return
        veh, gap_m = found
