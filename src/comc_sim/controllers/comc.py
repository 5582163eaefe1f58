"""The CoMC controller: the five steps of Section II-A, executed through the controller facade.

1. Each arriving ramp vehicle gets a stop at its place in the queue at the waiting position WP,
   S metres upstream of MP (eq. 17): the first at WP, the next one standstill spacing behind, and
   so on. SUMO brakes it there at its ``decel`` (= b). It registers with the control centre.
2. When the first n queue places are occupied by standing vehicles (and, per constraint b, the
   cooperation would begin at least T_sw after the last one began), the control centre appoints
   the facilitating vehicle F: the next mainline vehicle that can still reach v_C by the
   speed-change position SC, d upstream of MP.
3. F accepts (with probability ``acceptance_probability``; a refusal passes the request to the next
   vehicle), brakes to v_C so that it reaches SC at v_C, and holds v_C to EM, d' past MP. Its
   followers react through the car-following model only: state C is an outcome, not a command.
4. When F passes SC the platoon is released: member j accelerates from its standing position at
   the constant rate that brings it to v_C at MP at T_F - (n - j) h_C, where T_F = t_SC + d / v_C
   is F's arrival at MP (eqs. 15-16); the leader's rate is eq. (16).
5. Each member changes to the through lane into the created gap as soon as it is on the
   acceleration lane, holds v_C to EM and is then handed back to the car-following model.

Beyond the paper (docs/controller.md): members and F hold v_C without W99's safe speed as a
guarded chain; a gap with room for more takes up to n + ``extra_members`` of the waiting; a
cycle is called off when the gap or the merge area is not there; a member that cannot merge into
the created gap waits at a stop of its own near the end of the acceleration lane.

The controller is event-driven: it reads and commands only the vehicles taking part in a cycle,
so it costs little per simulation step. It talks to :class:`~comc_sim.controllers.base.Facade`
only, so it runs against the real SUMO and against a fake alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pandas as pd

from comc_sim.config import ConfigError
from comc_sim.controllers.base import Facade
from comc_sim.planner import Plan
from comc_sim.planner_inputs import PlannerParams
from comc_sim.run_scenario import CoMCSpec

LC_MODE_NONE = 0
"""SUMO lane-change mode: no lane changes at all (ramp vehicles before their merge)."""

LC_MODE_MERGE = 256
"""SUMO lane-change mode for the commanded merge: follow the TraCI request, avoid immediate
collisions (bits 8-9 = 1), no strategic, cooperative, speed-gain or keep-right changes of its own."""

LC_MODE_DEFAULT = 1621
"""SUMO's default lane-change mode, given back after the merge or when a merge fails."""

SPEED_MODE_TRAJECTORY = 30
"""SUMO speed mode of a released member from its release to EM, and of F from SC to EM:
acceleration and deceleration limits and right of way, but not the car-following safe speed
(bit 0), which would re-impose W99's own following behaviour on the planned platoon. On the ramp
members then lag 0.1 s per position; past MP, at h_C, every member sits exactly on W99's lower
following threshold CC0 + CC1 v and W99 brakes it (the 15th member of a 2C platoon fell from
83 to 63 km/h before EM, F to 62 km/h: the seed of stop-and-go). Safe by design (the planned
trajectories never close in, see ``min_planned_gap_m``; past MP all chain vehicles hold the same
v_C) and checked by gap guards (:meth:`CoMCController._guard`, :meth:`CoMCController._guard_chain`)."""

SPEED_MODE_DEFAULT = 31
"""SUMO's default speed mode (all checks), given back to a member and to F at EM, or when a guard
intervenes."""

STOPPED_MPS = 0.1
"""Speed under which a vehicle counts as standing (m/s)."""

QUEUE_MARGIN_M = 2.0
"""Extra net gap between queued vehicles beyond CC0 (m): their places are L + CC0 + 2 m apart. With
0.5 m, W99 vehicles braking onto the queue's tail needed an emergency brake about once in ten
900 s runs (2C, 1C); with 2 m none did in 28 runs (all six scenarios)."""

MERGE_GIVE_UP_BEFORE_END_M = 20.0
"""A member still on the acceleration lane when only its braking distance plus this is left to the
lane's end has failed to merge and is handed to SUMO's own merging (m)."""

GUARD_GAP_S = 0.5
"""Gap guard: a member whose net gap to the vehicle ahead falls below CC0 + 0.5 s * v is handed
back to SUMO's safe car-following at once (counted as ``guard_interventions``)."""

CHAIN_DECEL_MPS2 = 1.0
"""Chain guard: a chain vehicle (member past MP, F past SC) closing in on a slower vehicle ahead is
handed back to W99 while the gap still exceeds CC0 + CC1 v by what it needs to shed the closing
speed at this rate plus one second of it (m/s^2)."""

CHAIN_CLOSING_MPS = 0.1
"""Closing speeds below this count as following at the same speed (m/s)."""

CHAIN_CLEAR_M = 150.0
"""A chain vehicle with no slower vehicle within this distance ahead is checked twice a second
only (m): in 0.5 s even an emergency stop ahead (9 m/s^2) closes the gap by under 20 m, and the
chain guard then hands it back with more than 100 m left, where W99 needs under 3 m/s^2."""

SLOW_MPS = 3.0
"""A member on the acceleration lane fails at once when the through-lane vehicle beside it is
slower than v_C by this (m/s)."""

JAM_FRACTION = 0.5
"""At F's passage of SC the merge area counts as jammed where a through-lane vehicle is slower than
this fraction of v_C (a stricter test, like "any vehicle 3 m/s slower than v_C", called off one
cycle in four in 2B and 2C, mostly for the dip behind the previous cycle)."""

JAM_AREA_M = (-50.0, 440.0)
"""Where the jam test looks: from just before MP to 200 m past the acceleration lane, about as far
as a stop-and-go wave travels upstream (about 5 m/s) while the platoon drives to MP (m from MP)."""

LANE_END_MARGIN_M = 1.0
"""A failed member waiting for a gap stands this far before the end of the acceleration lane (m)."""

MP_WINDOW_S = 1.5
"""Members and F are watched this long around their planned passage of MP (s)."""


Ahead = Literal["chain", "clear", "watch"]
"""What a chain check found ahead of a chain vehicle (:meth:`CoMCController._chain_check`)."""


@dataclass
class Member:
    """One platoon member and its planned trajectory (positions relative to MP)."""

    veh: str
    index: int
    x0_m: float
    """Standing position at release (front bumper)."""
    start_s: float
    """Time the member starts to accelerate (a simulation step)."""
    accel_mps2: float
    mp_target_s: float
    """Planned arrival at MP."""
    cruise_s: float = math.nan
    """When the member reaches v_C: at MP (NaN) on the eq. (16) profile; earlier for a member
    released later than that profile would start (a larger platoon), which accelerates harder and
    then holds v_C to MP."""
    phase: Literal["waiting", "moving", "merged", "failed", "done"] = "waiting"
    mp_time_s: float = math.nan
    mp_speed_mps: float = math.nan
    merge_x_m: float = math.nan
    merge_requested: bool = False
    accel_end_s: float = math.nan
    """End of the commanded acceleration (a simulation step at or just after MP)."""
    cruising: bool = False
    """Holding v_C after the acceleration."""
    failed: bool = False
    """Could not merge into the created gap (kept after the member is done)."""
    guarded: bool = False
    """The gap guard handed this member to SUMO's safe car-following before MP."""
    safe_mode: bool = False
    """SUMO's safe speed is on again (at EM, on a failed merge, or from a guard intervention)."""
    ahead: Ahead = "watch"
    """What the last chain check found ahead (:meth:`CoMCController._chain_check`)."""
    merge_mode_set: bool = False
    hold_released: bool = False
    """A failed member's stop at the lane's end was dropped for a lane change request."""
    x_est_m: float = math.nan
    last_x_m: float = math.nan

    def x_nominal(self, t_s: float, v_c: float) -> float:
        """Planned position at ``t_s``: standing, accelerating at ``accel_mps2``, then at v_C."""
        cruise_s = self.mp_target_s if math.isnan(self.cruise_s) else self.cruise_s
        if t_s <= self.start_s:
            return self.x0_m
        if t_s <= cruise_s:
            return self.x0_m + 0.5 * self.accel_mps2 * (t_s - self.start_s) ** 2
        return (t_s - self.mp_target_s) * v_c


Phase = Literal["appointed", "braking", "released", "finished", "aborted"]


@dataclass
class Cycle:
    """One coordinative merging cycle: a gap creation and a platoon merge."""

    index: int
    appointed_s: float
    facilitator: str
    declined: list[str]
    waiting_at_appointment: int
    phase: Phase = "appointed"
    facilitator_leader: str | None = None
    sc_time_s: float = math.nan
    sc_x_m: float = math.nan
    sc_speed_mps: float = math.nan
    f_mp_planned_s: float = math.nan
    f_mp_time_s: float = math.nan
    leader_mp_time_s: float = math.nan
    leader_mp_expected_s: float = math.nan
    predicted_gap_s: float = math.nan
    leader_speed_mps: float = math.nan
    """Speed of F's leader when F passed SC."""
    """Gap at MP between F's leader and F, predicted at release from the leader's speed (s)."""
    f_em_s: float = math.nan
    f_done: bool = False
    f_chained: bool = False
    """F holds v_C in ``SPEED_MODE_TRAJECTORY`` (from SC, until EM or a chain-guard intervention)."""
    f_ahead: Ahead = "watch"
    members: list[Member] = field(default_factory=list)
    live_from: int = 0
    """Members before this index are done (not looked at any more)."""
    last_f_x_m: float = math.nan
    last_leader_x_m: float = math.nan


def crossing_time(t_s: float, dt_s: float, x_prev: float, x_now: float, at: float) -> float | None:
    """Time at which a position moving from ``x_prev`` (at t - dt) to ``x_now`` (at t) passed ``at``."""
    if math.isnan(x_prev) or not (x_prev < at <= x_now):
        return None
    return t_s - dt_s + dt_s * (at - x_prev) / (x_now - x_prev)


def mean_or_nan(values: list[float]) -> float:
    """Mean of the finite values, NaN if there are none (a cycle still under way)."""
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def min_planned_gap_m(members: list[Member], v_c: float, length_m: float, dt_s: float) -> float:
    """Smallest net gap between consecutive members along their planned trajectories (m)."""
    if len(members) < 2:
        return math.inf
    t = np.arange(min(m.start_s for m in members), members[-1].mp_target_s + 1.0, dt_s)
    xs = np.empty((len(members), len(t)))
    for k, m in enumerate(members):  # Member.x_nominal over the whole time grid at once
        cruise_s = m.mp_target_s if math.isnan(m.cruise_s) else m.cruise_s
        moving = np.clip(t, m.start_s, cruise_s) - m.start_s
        xs[k] = np.where(t <= cruise_s, m.x0_m + 0.5 * m.accel_mps2 * moving**2, (t - m.mp_target_s) * v_c)
    return float(np.min(xs[:-1] - xs[1:]) - length_m)


class CoMCController:
    """Coordinative Merging Control with a fixed plan (n, v_C, d) from the analytical planner."""

    def __init__(
        self,
        plan: Plan,
        params: PlannerParams,
        seed: int,
        settings: CoMCSpec | None = None,
        decision_period_s: float = 0.1,
    ) -> None:
        """``plan`` from :func:`comc_sim.planner.plan_for`; an infeasible plan makes this the base case."""
        self.plan = plan
        self.params = params
        self.settings = settings or CoMCSpec()
        self.decision_period_s = decision_period_s
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, 0xC03C]))
        self.active = plan.feasible
        self.inactive_reason = "" if plan.feasible else f"plan infeasible: {plan.reason}"
        self.cycles: list[Cycle] = []
        self.queue: list[str] = []
        """Registered ramp vehicles not yet released, downstream-first; queue[k] holds place k."""
        self._target: dict[str, float] = {}
        """Current stop of each queued vehicle (m, relative to MP)."""
        self._settled: set[str] = set()
        """Queued vehicles standing at the stop of their present place (nothing to do for them)."""
        self._end_holds: dict[str, float] = {}
        """Stops of failed members near the end of the acceleration lane (m from MP)."""
        self._appointed_ever: set[str] = set()
        self._last_release_s = -math.inf
        self._place_spacing_m = params.length + params.cc0 + QUEUE_MARGIN_M
        self._wait_x_m = -plan.wait_position_m if plan.feasible else math.nan
        self._sc_x_m = -plan.d_m if plan.feasible else math.nan
        self._decel_x_m = math.nan
        self._slow_every = max(1, round(self.settings.queue_period_s / decision_period_s))
        self._calls = 0
        self._active: list[Cycle] = []
        self.guard_interventions = 0
        self.chain_interventions = 0
        self.holds_refused = 0

    # ---- set-up ------------------------------------------------------------------------------
    def start(self, sim: Facade) -> None:
        """Check that WP and the facilitator's braking fit on the corridor; else say so and stop."""
        if not self.active:
            return
        geo = sim.geometry()
        p = self.plan
        room_m = geo.ramp_m - p.braking_distance_m
        if p.wait_position_m > room_m:
            raise ConfigError(
                f"waiting position S = {p.wait_position_m:.1f} m plus braking distance "
                f"{p.braking_distance_m:.1f} m does not fit on the {geo.ramp_m:.0f} m ramp "
                f"(allowed S <= {room_m:.1f} m)"
            )
        v_o = geo.main_speed_mps
        decel_m = max(0.0, (v_o**2 - p.v_c_mps**2) / (2 * self.settings.facilitator_decel_mps2))
        self._decel_x_m = self._sc_x_m - decel_m
        if -self._decel_x_m > geo.upstream_m:
            raise ConfigError(
                f"speed-change distance d = {p.d_m:.0f} m plus the facilitator's braking {decel_m:.0f} m "
                f"does not fit on the {geo.upstream_m:.0f} m upstream mainline"
            )
        if self.params.d_prime > geo.acc_lane_m + geo.downstream_m:
            raise ConfigError(f"EM at d' = {self.params.d_prime:.1f} m lies beyond the end of the corridor")

    def place_x_m(self, k: int) -> float:
        """Front-bumper position of queue place k: WP, then one standstill spacing behind per place."""
        return self._wait_x_m - k * self._place_spacing_m

    # ---- the decision step ---------------------------------------------------------------------
    def step(self, sim: Facade) -> None:
        """One decision: register arrivals, count and appoint, steer F and the released platoons."""
        if not self.active:
            return
        now = sim.time_s()
        slow = self._calls % self._slow_every == 0
        self._calls += 1
        for veh in sim.departed():
            if sim.stream(veh) == "ramp":
                self._register(sim, veh)
        if slow:
            self._tidy_queue(sim)
            if not self.cycles or self.cycles[-1].phase not in ("appointed", "braking"):
                self._maybe_appoint(sim, now)
        for cycle in self._active:
            self._drive_cycle(sim, now, cycle, slow)
        self._active = [c for c in self._active if c.phase in ("appointed", "braking", "released")]

    def _register(self, sim: Facade, veh: str) -> None:
        """Step 1: a new ramp vehicle may not change lanes and gets a stop in the queue."""
        sim.set_lane_change_mode(veh, LC_MODE_NONE)
        self.queue.append(veh)
        k = len(self.queue) - 1
        limit = self._front_limit() if k == 0 else self._rear_limit(sim, self.queue[k - 1])
        self._stop_at(sim, veh, min(self.place_x_m(k), limit - self._place_spacing_m))

    def _tidy_queue(self, sim: Facade) -> None:
        """Move the queue up, one standing vehicle at a time, and retry refused stops.

        Queue vehicle k stops at its place k, but never closer than one place spacing behind where
        the vehicle ahead stands or will stop, whichever is further back. A stop is moved forward
        only while its vehicle stands (it resumes and drives to the new one), so no vehicle ever
        closes in on a standing one without a stop of its own, which SUMO brakes to at b (left to
        W99, a vehicle closing in on a standing queue needs an emergency brake now and then). A
        vehicle entering behind a long queue may be too close to brake for its stop: SUMO refuses
        it (``holds_refused``), the vehicle follows by car-following, and it is asked again here.
        Between appointment and release nobody moves up: the platoon is the vehicles standing at
        F's passage of SC (a vehicle creeping to its new place then lagged its plan and failed).
        """
        limit = self._front_limit()
        frozen = bool(self.cycles) and self.cycles[-1].phase in ("appointed", "braking")
        for k, veh in enumerate(self.queue):
            place = self.place_x_m(k)
            current = self._target.get(veh)
            if current == place and veh in self._settled:
                limit = current  # stands at its final place: nothing to read or move
                continue
            target = min(place, limit - self._place_spacing_m)
            if current is None:
                self._stop_at(sim, veh, target)
            elif frozen:
                pass  # who is released is decided at SC, from where they stand: nobody moves up now
            elif (target > current + 0.3 or target == place != current) and sim.is_stopped(veh):
                if sim.move_hold(veh, target):
                    self._target[veh] = target
                else:
                    self.holds_refused += 1
            limit = self._rear_limit(sim, veh)
            if self._target.get(veh) == place == limit and sim.is_stopped(veh):
                self._settled.add(veh)

    def _front_limit(self) -> float:
        """How far forward the queue's head may stop: behind the latest platoon's last member.

        Until that member starts it stands where it waited; after, the head may go up to WP.
        """
        for cycle in reversed(self.cycles):
            if cycle.members:
                last = cycle.members[-1]
                return last.x0_m if last.phase == "waiting" else math.inf
        return math.inf

    def _rear_limit(self, sim: Facade, veh: str) -> float:
        """Where the vehicle behind ``veh`` may stop up to (plus one place spacing).

        ``veh``'s stop while it drives to it or stands there; where it stands if it stands short
        of its stop, or has none.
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
        """Give ``veh`` its first stop; a refusal is counted and retried by :meth:`_tidy_queue`."""
        if sim.hold(veh, target):
            self._target[veh] = target
        else:
            self.holds_refused += 1

    def waiting(self, sim: Facade) -> int:
        """Step 2: how many vehicles from the front of the queue stand waiting.

        None until the head stands at WP (its place 0), where the plan's acceleration (eq. 16)
        starts; then the vehicles standing at their stops behind it (one whose stop SUMO refused
        and that only stands in the queue by car-following may start to creep at any time). They
        may stand a little off their places; each member's trajectory starts from where it stands.
        """
        if not self.queue:
            return 0
        head = self.queue[0]
        if self._target.get(head) != self.place_x_m(0) or not sim.is_stopped(head):
            return 0
        count = 1
        for veh in self.queue[1:]:
            if not sim.is_stopped(veh):
                break
            count += 1
        return count

    def _maybe_appoint(self, sim: Facade, now: float) -> None:
        """Steps 2-3: with n waiting, appoint F; a refusal passes the request to the next vehicle."""
        waiting = self.waiting(sim)
        if waiting < self.plan.n:
            return
        gap_s = self.plan.t_sw_s if self.settings.enforce_shockwave_gap else 0.0
        earliest_sc_s = self._last_release_s + gap_s
        geo = sim.geometry()
        if now + (self._sc_x_m + geo.upstream_m) / geo.main_speed_mps < earliest_sc_s:
            return  # every vehicle now on the mainline would pass SC too soon after the last release
        # Candidates: mainline vehicles still upstream of the point where F must begin to brake,
        # whose passage of SC keeps constraint b. Scanned from the upstream end (only the few
        # vehicles there are read), then offered the request in the order they will reach SC.
        candidates: list[str] = []
        for veh in reversed(sim.vehicles("main")):
            x = sim.x_m(veh)
            sc_eta_s = now + (self._sc_x_m - x) / max(sim.speed_mps(veh), 1.0)
            if x >= self._decel_x_m or sc_eta_s < earliest_sc_s:
                break
            if veh not in self._appointed_ever:
                candidates.append(veh)
        declined: list[str] = []
        p = self.plan
        # The created gap is the headway ahead of F plus d / v_C - d / v_O (eq. 23); the plan counts
        # on a headway of h_O, which only about a third of Poisson headways reach: pass over a
        # vehicle whose gap ahead is too short for the whole platoon.
        needed_headway_s = p.g_require_s - (p.d_m / p.v_c_mps - p.d_m / self.params.v_o)
        for veh in reversed(candidates):
            ahead = sim.leader(veh)
            if ahead is not None:
                headway_s = (ahead[1] + self.params.length) / max(sim.speed_mps(veh), 1.0)
                if headway_s < needed_headway_s:
                    continue
            self._appointed_ever.add(veh)
            if self._rng.random() < self.settings.acceptance_probability:
                cycle = Cycle(
                    index=len(self.cycles),
                    appointed_s=now,
                    facilitator=veh,
                    declined=declined,
                    waiting_at_appointment=waiting,
                )
                self.cycles.append(cycle)
                self._active.append(cycle)
                return
            declined.append(veh)

    # ---- one cycle -----------------------------------------------------------------------------
    def _drive_cycle(self, sim: Facade, now: float, cycle: Cycle, slow: bool) -> None:
        """Steps 3-5 for one cycle."""
        dt = max(sim.step_length_s(), self.decision_period_s)
        if cycle.phase in ("appointed", "braking"):
            self._approach_sc(sim, now, dt, cycle)
        if cycle.phase == "released":
            self._watch_mainline(sim, now, dt, cycle)
            self._steer_platoon(sim, now, dt, cycle, slow)
            if cycle.f_done and all(m.phase == "done" for m in cycle.members):
                cycle.phase = "finished"

    def _approach_sc(self, sim: Facade, now: float, dt: float, cycle: Cycle) -> None:
        """Step 3: F brakes at ``facilitator_decel_mps2`` to reach v_C exactly at SC; then release."""
        p, f = self.plan, cycle.facilitator
        x_f = sim.x_m(f)
        if cycle.phase == "appointed":
            v_f = sim.speed_mps(f)
            to_sc = self._sc_x_m - x_f
            b = self.settings.facilitator_decel_mps2
            braking_m = (v_f**2 - p.v_c_mps**2) / (2 * b)
            if to_sc - v_f * dt <= braking_m:  # brake now, or the next step would be too late
                # A linear speed change that covers exactly the distance left to SC: v_C at SC.
                if v_f > p.v_c_mps and to_sc > 0:
                    sim.slow_down(f, p.v_c_mps, 2 * to_sc / (v_f + p.v_c_mps))
                cycle.phase = "braking"
        t_sc = crossing_time(now, dt, cycle.last_f_x_m, x_f, self._sc_x_m)
        cycle.last_f_x_m = x_f
        if t_sc is not None:
            sim.set_speed(f, p.v_c_mps)
            cycle.sc_speed_mps = sim.speed_mps(f)
            cycle.sc_time_s = t_sc
            cycle.f_mp_planned_s = t_sc + p.d_m / p.v_c_mps
            cycle.f_em_s = t_sc + (p.d_m + self.params.d_prime) / p.v_c_mps
            self._last_release_s = t_sc
            leader = sim.leader(f)
            if leader is not None:
                cycle.facilitator_leader = leader[0]
                x_l, v_l = x_f + leader[1] + self.params.length, max(sim.speed_mps(leader[0]), 0.1)
                cycle.last_leader_x_m, cycle.leader_speed_mps = x_l, v_l
                cycle.leader_mp_expected_s = now - x_l / v_l  # at its present speed
            members = [] if self._merge_area_congested(sim) else self._platoon_that_fits(sim, now, cycle)
            if not members:  # no room ahead of F: the cooperation is called off, nobody is released
                cycle.phase = "aborted"
                sim.set_speed(f, None)
                cycle.f_done = True
                return
            self._release(cycle, members)
            sim.set_speed_mode(f, SPEED_MODE_TRAJECTORY)  # F holds v_C exactly, as the platoon does
            cycle.f_chained = True

    def _merge_area_congested(self, sim: Facade) -> bool:
        """Whether the through lane around the acceleration lane is jammed (``JAM_FRACTION``).

        A platoon released then meets the congestion at MP at v_C: in 2C (seed 8) one did, braked
        hard on the acceleration lane, and W99 (members handed back one by one) rear-ended ten.
        """
        slow = JAM_FRACTION * self.plan.v_c_mps
        for stream in ("main", "ramp"):
            for veh in sim.vehicles(stream):
                x = sim.x_m(veh)
                if x > JAM_AREA_M[1]:
                    continue
                if x < JAM_AREA_M[0]:
                    break  # downstream-first: the rest are further upstream
                if sim.on_acceleration_lane(veh) or (stream == "ramp" and x < 0):
                    continue
                if sim.speed_mps(veh) < slow:
                    return True
        return False

    def _platoon_that_fits(self, sim: Facade, now: float, cycle: Cycle) -> list[Member]:
        """The waiting vehicles that fit into the gap F's leader will actually leave at MP, planned.

        The plan assumes F's leader keeps v_O (eq. 23); if it is slower (a disturbance left over from
        earlier), the gap at MP is T_F - T_leader, predicted from the leader's present speed, and
        only as many members are released as the gap constraint a allows; the others wait. If the
        gap has room for more than n and more wait, up to ``extra_members`` more are released, as
        long as their planned trajectories are within a_max and keep CC0 apart
        (:meth:`_plan_members`).
        """
        p = self.plan
        cycle.predicted_gap_s = cycle.f_mp_planned_s - cycle.leader_mp_expected_s
        most = min(p.n + self.settings.extra_members, max(p.n, self.waiting(sim)))
        if cycle.facilitator_leader is None or not math.isfinite(cycle.predicted_gap_s):
            fits = most
        elif cycle.leader_speed_mps < p.v_c_mps:
            return []  # the mainline ahead of F is slower than the platoon: it would close the gap
        else:
            spare = p.g_require_s - p.n * p.h_c_s  # h_O (tabulated) or h_C (printed), beyond n h_C
            fits = math.floor((cycle.predicted_gap_s - spare) / p.h_c_s + 1e-9)
        size = max(0, min(most, fits))
        members = self._plan_members(sim, now, cycle, size) if size else []
        while size > p.n and not self._feasible(members):
            size -= 1
            members = self._plan_members(sim, now, cycle, size)
        return members

    def _plan_members(self, sim: Facade, now: float, cycle: Cycle, size: int) -> list[Member]:
        """Trajectories of the first ``size`` queued vehicles: member j at MP at T_F - (size - j) h_C.

        Each starts from where it stands with the constant acceleration that reaches v_C at MP
        (eq. 16 for the leader), at the time that profile needs. In a platoon of more than n that
        start would lie before the release: the leader then starts at once, accelerates harder and
        holds v_C from the moment it reaches it, and every follower drives the leader's profile
        delayed so that it passes MP h_C after the one ahead (it keeps at least its standing gap
        plus about 0.8 s of its speed to the one ahead).
        """
        p = self.plan
        xs = [sim.x_m(veh) for veh in self.queue[:size]]
        targets = [cycle.f_mp_planned_s - (size - j) * p.h_c_s for j in range(size)]
        lead_m = max(-xs[0], 1.0)
        # eq. (16) for everybody; the leader's start is F's passage of SC, up to a step in the past
        if targets[0] - 2 * lead_m / p.v_c_mps >= now - max(sim.step_length_s(), self.decision_period_s):
            members = []
            for j, (x0, target) in enumerate(zip(xs, targets, strict=True)):
                distance = max(-x0, 1.0)
                start, accel = target - 2 * distance / p.v_c_mps, p.v_c_mps**2 / (2 * distance)
                members.append(Member(self.queue[j], j, x0, start, accel, target, x_est_m=x0, last_x_m=x0))
            return members
        room = p.v_c_mps * (targets[0] - now) - lead_m  # distance "lost" to the acceleration phase
        accel = p.v_c_mps**2 / (2 * room) if room > 0 else math.inf
        members = []
        for j, (x0, target) in enumerate(zip(xs, targets, strict=True)):
            delay = j * p.h_c_s - (xs[0] - x0) / p.v_c_mps
            members.append(
                Member(
                    self.queue[j],
                    j,
                    x0,
                    now + delay,
                    accel,
                    target,
                    cruise_s=now + delay + p.v_c_mps / accel,
                    x_est_m=x0,
                    last_x_m=x0,
                )
            )
        return members

    def _feasible(self, members: list[Member]) -> bool:
        """Within a_max, and consecutive members never closer than CC0 along their plans."""
        par = self.params
        if any(m.accel_mps2 > par.a_max for m in members):
            return False
        return min_planned_gap_m(members, self.plan.v_c_mps, par.length, 0.1) >= par.cc0

    def _release(self, cycle: Cycle, members: list[Member]) -> None:
        """Step 4: the planned members leave the queue; member j reaches MP at T_F - (size - j) h_C."""
        cycle.phase = "released"
        cycle.members = members
        released, self.queue = self.queue[: len(members)], self.queue[len(members) :]
        for veh in released:
            self._target.pop(veh, None)
            self._settled.discard(veh)
        # The queue moves up from the next queue period on (:meth:`_tidy_queue`).

    def _watch_mainline(self, sim: Facade, now: float, dt: float, cycle: Cycle) -> None:
        """Record F's and its leader's passage of MP (near the planned times); F holds v_C to EM."""
        if not cycle.f_done:
            if now >= cycle.f_em_s:
                sim.set_speed(cycle.facilitator, None)
                if cycle.f_chained:
                    sim.set_speed_mode(cycle.facilitator, SPEED_MODE_DEFAULT)
                    cycle.f_chained = False
                cycle.f_done = True
            elif math.isnan(cycle.f_mp_time_s) and now >= cycle.f_mp_planned_s - MP_WINDOW_S:
                x_f = sim.x_m(cycle.facilitator)
                cycle.f_mp_time_s = crossing_time(now, dt, cycle.last_f_x_m, x_f, 0.0) or math.nan
                cycle.last_f_x_m = x_f
        lead = cycle.facilitator_leader
        if (
            lead is not None
            and math.isnan(cycle.leader_mp_time_s)
            and cycle.last_leader_x_m < 0
            and now >= cycle.leader_mp_expected_s - MP_WINDOW_S
        ):
            x_l = sim.x_m(lead)
            cycle.leader_mp_time_s = crossing_time(now, dt, cycle.last_leader_x_m, x_l, 0.0) or math.nan
            cycle.last_leader_x_m = x_l

    def _steer_platoon(self, sim: Facade, now: float, dt: float, cycle: Cycle, slow: bool) -> None:
        """Step 5: launch each member on its planned trajectory, merge it, hand it back at EM.

        Members are read only where it matters (around MP, on the acceleration lane) and on the
        ``slow`` calls, when the ramp gap guard compares each with the member ahead. Past MP the
        members and F form a chain holding v_C, watched by :meth:`_guard_chain`.
        """
        p = self.plan
        ahead_x = math.inf  # fresh position of the member ahead on the ramp lane, for the gap guard
        members = cycle.members
        while cycle.live_from < len(members) and members[cycle.live_from].phase == "done":
            cycle.live_from += 1
        for m in members[cycle.live_from :]:
            if m.phase == "done":
                continue
            if m.phase == "waiting":
                if now + 0.5 * dt < m.start_s:
                    ahead_x = m.x0_m
                    continue
                self._launch(sim, now, dt, m)
            if m.phase == "moving":
                needs_x = slow or now >= m.mp_target_s - MP_WINDOW_S
            else:  # merged members leave control at a known time; failed ones keep trying to merge
                needs_x = m.phase == "failed"
            if needs_x:
                x = sim.x_m(m.veh)
                if math.isnan(x):  # teleported by SUMO (stuck too long): out of control, counted
                    m.phase, m.failed = "done", True
                    self._end_holds.pop(m.veh, None)
                    continue
                t_mp = crossing_time(now, dt, m.last_x_m, x, 0.0)
                if t_mp is not None:
                    m.mp_time_s, m.mp_speed_mps = t_mp, sim.speed_mps(m.veh)
                m.last_x_m = m.x_est_m = x
            if m.phase == "moving":
                if not m.cruising and now >= m.accel_end_s - 1e-9:
                    sim.set_speed(m.veh, p.v_c_mps)  # at MP (or sooner): hold v_C (eq. 18) to EM
                    m.cruising = True
                if needs_x:
                    if m.x_est_m < 0:
                        self._guard(sim, m, ahead_x)
                    ahead_x = m.x_est_m
                    if m.x_est_m >= 0:
                        self._merge(sim, m)
                else:
                    ahead_x = math.inf
            elif m.phase == "merged" and now >= m.mp_target_s + self.params.d_prime / p.v_c_mps:
                sim.set_speed(m.veh, None)  # at EM: back to normal driving
                self._to_safe_mode(sim, m)
                m.phase = "done"
            elif m.phase == "failed":
                self._merge_late(sim, m)
        self._guard_chain(sim, cycle, slow)

    def _launch(self, sim: Facade, now: float, dt: float, m: Member) -> None:
        """Start a member's constant acceleration so that it passes MP at its planned time.

        SUMO moves a vehicle by v(t + dt) dt each step, so after N steps at acceleration a it has
        covered a dt^2 N (N + 1) / 2: the rate is chosen to cover the distance to MP exactly in the
        N = (T_j - now) / dt steps left (it differs from v_C^2 / 2D by well under 1 %). A member
        of a platoon of more than n (``cruise_s`` set) accelerates for K steps to v_C and holds it
        for the N - K left, K chosen (rounded up) so that the two cover the distance to MP.
        """
        steps = max((m.mp_target_s - now) / dt, 1.0)
        distance = -m.x0_m
        if math.isnan(m.cruise_s):
            m.accel_mps2 = 2 * distance / (dt * dt * steps * (steps + 1))
            whole = math.ceil(steps - 1e-9)
        else:
            # K steps at a to v_C = K a dt cover v_C dt (K + 1) / 2, the N - K steps at v_C the rest.
            v_c = self.plan.v_c_mps
            whole = max(1, math.ceil(2 * steps + 1 - 2 * distance / (v_c * dt) - 1e-9))
            m.accel_mps2 = v_c / (whole * dt)
        sim.release(m.veh)
        sim.set_speed_mode(m.veh, SPEED_MODE_TRAJECTORY)
        sim.set_acceleration(m.veh, m.accel_mps2, whole * dt)
        m.accel_end_s = now + whole * dt
        m.phase = "moving"

    def _to_safe_mode(self, sim: Facade, m: Member) -> None:
        """Give a member SUMO's safe car-following back (once)."""
        if not m.safe_mode:
            m.safe_mode = True
            sim.set_speed_mode(m.veh, SPEED_MODE_DEFAULT)

    def _guard(self, sim: Facade, m: Member, ahead_x: float) -> None:
        """On the ramp: hand a member to SUMO's safe car-following if it is closer than planned."""
        if m.safe_mode or math.isinf(ahead_x):
            return
        gap = ahead_x - self.params.length - m.x_est_m
        if gap < self.params.cc0 + GUARD_GAP_S * sim.speed_mps(m.veh):
            m.guarded = True
            self.guard_interventions += 1
            self._to_safe_mode(sim, m)

    def _guard_chain(self, sim: Facade, cycle: Cycle, slow: bool) -> None:
        """Past MP, watch the chain of members and F that hold v_C without W99's safe speed.

        The chain, front to back, is the members past MP, then F (from SC). A chain vehicle whose
        leader is the chain vehicle just ahead of it, itself holding v_C, keeps its gap, and one
        with nothing slower within ``CHAIN_CLEAR_M`` cannot close in within half a second: they are
        checked on the ``slow`` calls only. Every other one is checked each step and handed back to
        W99 when it closes in on a slower vehicle (:meth:`_chain_gap_ok`); the one behind it then
        closes in on it and follows a step later. Counted as ``chain_interventions``.
        """
        pred: str | None = None
        pred_held = False
        for m in cycle.members[cycle.live_from :]:
            if m.phase not in ("moving", "merged") or m.x_est_m < 0:
                continue
            held = not m.safe_mode
            if held and (slow or not self._relaxed(m.ahead, pred_held)):
                m.ahead, ok = self._chain_check(sim, m.veh, pred if pred_held else None)
                if not ok:
                    m.guarded = True
                    self.chain_interventions += 1
                    self._to_safe_mode(sim, m)
                    held = False
            pred, pred_held = m.veh, held
        if cycle.f_chained and not cycle.f_done:
            leading = pred if pred_held else None
            if slow or not self._relaxed(cycle.f_ahead, pred_held):
                cycle.f_ahead, ok = self._chain_check(sim, cycle.facilitator, leading)
                if not ok:
                    self.chain_interventions += 1
                    cycle.f_chained = False
                    sim.set_speed_mode(cycle.facilitator, SPEED_MODE_DEFAULT)

    @staticmethod
    def _relaxed(ahead: Ahead, pred_held: bool) -> bool:
        """Whether a chain vehicle may wait for the next slow call to be checked again."""
        return ahead == "clear" or (ahead == "chain" and pred_held)

    def _chain_check(self, sim: Facade, veh: str, held_ahead: str | None) -> tuple[Ahead, bool]:
        """(what is ahead, may keep holding v_C) for the chain vehicle ``veh``.

        Ahead is "chain" (the held chain vehicle ``held_ahead``, at the same speed), "clear"
        (nothing within ``CHAIN_CLEAR_M``, or nothing slower) or "watch" (check every step).
        """
        found = sim.leader(veh)
        if found is None:
            return "clear", True
        if found[0] == held_ahead:
            return "chain", True
        speed, leader_speed = sim.speed_mps(veh), sim.speed_mps(found[0])
        clear = found[1] >= CHAIN_CLEAR_M and leader_speed >= speed - CHAIN_CLOSING_MPS
        return ("clear" if clear else "watch"), self._chain_gap_ok(speed, leader_speed, found[1])

    def _chain_gap_ok(self, speed_mps: float, leader_mps: float, gap_m: float) -> bool:
        """Whether a vehicle holding ``speed_mps`` may go on holding it behind a leader.

        No if the net gap is under CC0 + CC1 v / 2, or if it closes in on a slower leader and the
        gap left above CC0 + CC1 v is less than the closing speed shed at ``CHAIN_DECEL_MPS2``
        plus one second of it.
        """
        par = self.params
        if gap_m < par.cc0 + 0.5 * par.cc1 * speed_mps:
            return False
        closing = speed_mps - leader_mps
        if closing <= CHAIN_CLOSING_MPS:
            return True
        return gap_m >= par.cc0 + par.cc1 * speed_mps + closing**2 / (2 * CHAIN_DECEL_MPS2) + closing

    def _merge(self, sim: Facade, m: Member) -> None:
        """On the acceleration lane: change lanes into a free gap, still holding v_C.

        Free: enough net gap (:meth:`_merge_gap_m`) to the vehicle ahead and to the one behind on the
        through lane; in the created gap, as planned, that is always the case. A member that has
        found none when only its braking distance plus ``MERGE_GIVE_UP_BEFORE_END_M`` is left, or
        that finds the through lane beside it congested, has failed: it gets a stop near the lane's
        end (:meth:`_hold_at_lane_end`) and goes on looking for a free gap (:meth:`_merge_late`).
        """
        if not m.merge_mode_set:
            m.merge_mode_set = True
            sim.set_lane_change_mode(m.veh, LC_MODE_MERGE)
        if not sim.on_acceleration_lane(m.veh):
            if m.merge_requested:  # the change has happened
                m.merge_x_m = m.x_est_m
                m.phase = "merged"
                sim.set_lane_change_mode(m.veh, LC_MODE_DEFAULT)
            return  # still on the ramp
        v = sim.speed_mps(m.veh)
        to_end = sim.geometry().acc_lane_m - m.x_est_m
        neighbours = sim.through_lane_neighbours(m.veh)
        ahead = neighbours[0]
        congested = (
            ahead is not None and ahead[1] < to_end and sim.speed_mps(ahead[0]) < self.plan.v_c_mps - SLOW_MPS
        )
        if congested or to_end < v**2 / (2 * self.params.b) + MERGE_GIVE_UP_BEFORE_END_M:
            # Failed: a stop of its own near the lane's end (SUMO brakes it there at b), and a merge
            # later into whatever free gap comes by. A congested through lane fails the member at
            # once, while it can still brake for a stop behind the ones already taken.
            m.phase, m.failed = "failed", True
            self._to_safe_mode(sim, m)
            sim.set_speed(m.veh, None)
            self._hold_at_lane_end(sim, m)
            return
        if self._gap_free(sim, m, v, neighbours):
            self._request_change(sim, m)

    def _hold_at_lane_end(self, sim: Facade, m: Member) -> None:
        """Give a failed member a stop of its own near the end of the acceleration lane.

        The first stands 1 m before the end, the next one place spacing behind the rearmost stop
        still taken: W99 alone, closing in on a standing vehicle, keeps its speed once inside CC0 +
        CC1 v (SUMO's MSCFModel_W99 sets no deceleration when the leader stands) and collided
        with failed members already waiting there (2A, seed 1: 52 collisions in one run).
        """
        end = sim.geometry().acc_lane_m - LANE_END_MARGIN_M
        place = min([end + self._place_spacing_m, *self._end_holds.values()]) - self._place_spacing_m
        if place > m.x_est_m and sim.hold(m.veh, place):
            self._end_holds[m.veh] = place
        else:
            self.holds_refused += 1

    def _merge_late(self, sim: Facade, m: Member) -> None:
        """A failed member: safe car-following, its stop at the lane's end, a change into a free gap."""
        if not sim.on_acceleration_lane(m.veh):
            if m.x_est_m >= 0 and m.merge_requested:
                m.merge_x_m = m.x_est_m
                sim.set_lane_change_mode(m.veh, LC_MODE_DEFAULT)
                sim.set_speed(m.veh, None)
                m.phase = "done"
                self._end_holds.pop(m.veh, None)
            return
        if self._gap_free(sim, m, sim.speed_mps(m.veh), sim.through_lane_neighbours(m.veh)):
            sim.release(m.veh)  # drop or leave its stop, for this step's change
            m.hold_released = True
            self._request_change(sim, m)
        elif m.hold_released and m.veh in self._end_holds:
            m.hold_released = not sim.hold(m.veh, self._end_holds[m.veh])  # the change did not happen

    def _request_change(self, sim: Facade, m: Member) -> None:
        """Ask for the change to the through lane for one step only.

        So SUMO never carries out an old request into a gap that has closed since.
        """
        sim.change_lane(m.veh, 1, max(sim.step_length_s(), self.decision_period_s))
        m.merge_requested = True

    def _gap_free(
        self,
        sim: Facade,
        m: Member,
        v: float,
        neighbours: tuple[tuple[str, float] | None, tuple[str, float] | None],
    ) -> bool:
        """Whether the through lane has a free gap beside the member now (``neighbours`` read now).

        A member behind a slower through-lane vehicle matches its speed (in W99's safe mode), so
        the gap ahead can open.
        """
        ahead, behind = neighbours
        if ahead is not None:
            ahead_speed = sim.speed_mps(ahead[0])
            if ahead_speed < self.plan.v_c_mps - CHAIN_CLOSING_MPS:
                # Every vehicle of the chain holds exactly v_C (that is what makes it safe without
                # W99's safe speed): a member that must be slower is handed back to W99 first.
                self._to_safe_mode(sim, m)
                sim.set_speed(m.veh, ahead_speed)
            if ahead[1] < self._merge_gap_m(v, ahead_speed, m.failed):
                return False
        return behind is None or behind[1] >= self._merge_gap_m(sim.speed_mps(behind[0]), v, m.failed)

    def _merge_gap_m(self, follower_mps: float, leader_mps: float, late: bool) -> float:
        """Net gap a lane change needs between a follower and its new leader (m).

        Half the W99 following distance, CC0 + CC1 v / 2, plus the distance to shed any closing
        speed at the braking rate b. A failed member merging late, in W99's safe mode and often
        into a stream slower than itself, needs the whole following distance CC0 + CC1 v: with half
        of it, W99 braked one at 9 m/s^2 just after its change (2A, extra_members = 0, seed 2). Its
        closing speed counts at 2 b, as the follower brakes while the member accelerates (at up to
        a_max = b): shed at b, a member starting from the lane's end needed about 230 m behind it
        and waited up to 17 min for them (2C, seed 10); with 2 b, about 130 m and 3.6 min.
        """
        closing = max(0.0, follower_mps - leader_mps)
        time_gap_s = self.params.cc1 if late else 0.5 * self.params.cc1
        shed = 2 * self.params.b if late else self.params.b
        return self.params.cc0 + time_gap_s * follower_mps + closing**2 / (2 * shed)

    # ---- results -----------------------------------------------------------------------------
    def tables(self) -> dict[str, pd.DataFrame]:
        """The ``cycles`` table: plan against execution for every merging cycle."""
        p = self.plan
        rows = []
        for c in self.cycles:
            members = c.members
            mp_times = [m.mp_time_s for m in members]
            headways = np.diff(mp_times) if len(mp_times) > 1 else np.array([])
            lead = members[0] if members else None
            rows.append(
                {
                    "cycle": c.index,
                    "phase": c.phase,
                    "planned_n": p.n,
                    "planned_v_c_kmh": p.v_c_mps * 3.6,
                    "planned_d_m": p.d_m,
                    "platoon_size": len(members),
                    "waiting_at_appointment": c.waiting_at_appointment,
                    "appointed_s": c.appointed_s,
                    "facilitator": c.facilitator,
                    "declined": ",".join(c.declined),
                    "release_s": c.sc_time_s,
                    "facilitator_speed_at_sc_kmh": c.sc_speed_mps * 3.6,
                    "facilitator_mp_planned_s": c.f_mp_planned_s,
                    "facilitator_mp_s": c.f_mp_time_s,
                    "leader_mp_planned_s": lead.mp_target_s if lead else math.nan,
                    "leader_mp_s": lead.mp_time_s if lead else math.nan,
                    "leader_arrival_error_s": (lead.mp_time_s - lead.mp_target_s) if lead else math.nan,
                    "leader_speed_at_mp_kmh": lead.mp_speed_mps * 3.6 if lead else math.nan,
                    "mean_member_speed_at_mp_kmh": mean_or_nan([m.mp_speed_mps for m in members]) * 3.6,
                    "planned_h_c_s": p.h_c_s,
                    "headways_at_mp_s": ",".join(f"{h:.3f}" for h in headways),
                    "mean_headway_at_mp_s": float(np.mean(headways)) if len(headways) else math.nan,
                    "max_headway_error_s": (
                        float(np.max(np.abs(headways - p.h_c_s))) if len(headways) else math.nan
                    ),
                    "gap_at_mp_s": c.f_mp_time_s - c.leader_mp_time_s,
                    "predicted_gap_at_mp_s": c.predicted_gap_s,
                    "g_create_s": p.g_create_s,
                    "merge_positions_m": ",".join(f"{m.merge_x_m:.1f}" for m in members),
                    "merge_failures": sum(m.failed for m in members),
                    "failed_members": ",".join(m.veh for m in members if m.failed),
                    "guarded_members": ",".join(m.veh for m in members if m.guarded),
                }
            )
        return {"cycles": pd.DataFrame(rows)}

    def summary(self) -> dict[str, object]:
        """CoMC figures for ``summary.json``."""
        released = [c for c in self.cycles if c.members]
        leaders = [c.members[0] for c in released if math.isfinite(c.members[0].mp_time_s)]
        sizes = [len(c.members) for c in released]
        members = [m for c in released for m in c.members]
        return {
            "controller": "comc",
            "comc_active": self.active,
            "comc_inactive_reason": self.inactive_reason,
            "plan": self.plan.as_json(),
            "cycles": len(released),
            "cycles_aborted": sum(c.phase == "aborted" for c in self.cycles),
            "requests_declined": sum(len(c.declined) for c in self.cycles),
            "mean_platoon_size": float(np.mean(sizes)) if sizes else math.nan,
            "arrival_error_s": mean_or_nan([abs(m.mp_time_s - m.mp_target_s) for m in leaders]),
            "merge_failures": sum(m.failed for m in members),
            "guard_interventions": self.guard_interventions,
            "chain_interventions": self.chain_interventions,
            "holds_refused": self.holds_refused,
            "ramp_queue_at_end": len(self.queue),
        }
