"""The CoMC controller: the five steps of Section II-A, executed through the controller facade.

1. Each arriving ramp vehicle gets a stop at its place in the queue at the waiting position WP,
   S metres upstream of MP (eq. 17): the first at WP, the next one standstill spacing behind, and
   so on. SUMO brakes it there at its ``decel`` (= b). It registers with the control centre
   (:mod:`.queue`).
2. When the first n queue places are occupied by standing vehicles (and, per constraint b, the
   cooperation would begin at least T_sw after the last one began), the control centre appoints
   the facilitating vehicle F: the next mainline vehicle that can still reach v_C by the
   speed-change position SC, d upstream of MP (:mod:`.facilitator`).
3. F accepts (with probability ``acceptance_probability``; a refusal passes the request to the next
   vehicle), brakes to v_C so that it reaches SC at v_C, and holds v_C to EM, d' past MP. Its
   followers react through the car-following model only: state C is an outcome, not a command.
4. When F passes SC the platoon is released: member j accelerates from its standing position at
   the constant rate that brings it to v_C at MP at T_F - (n - j) h_C, where T_F = t_SC + d / v_C
   is F's arrival at MP (eqs. 15-16); the leader's rate is eq. (16) (:mod:`.release`).
5. Each member changes to the through lane into the created gap as soon as it is on the
   acceleration lane, holds v_C to EM and is then handed back to the car-following model
   (:mod:`.platoon`, :mod:`.merge`).

Beyond the paper (docs/controller.md): members and F hold v_C without W99's safe speed as a
guarded chain (:mod:`.guards`); a gap with room for more takes up to n + ``extra_members`` of the
waiting; a cycle is called off when the gap or the merge area is not there; a member that misses
the created gap waits at a stop of its own near the end of the acceleration lane.

The controller is event-driven: it reads and commands only the vehicles taking part in a cycle,
so it costs little per simulation step. It talks to :class:`~comc_sim.controllers.base.Facade`
only, so it runs against the real SUMO and against a fake alike.
"""

from __future__ import annotations

import math

import pandas as pd

from comc_sim.config import ConfigError
from comc_sim.controllers.base import NO_NEEDS, Facade, Role
from comc_sim.controllers.comc import results
from comc_sim.controllers.comc.anticipation import STOP_APPROACH_DECEL_MPS2
from comc_sim.controllers.comc.delays import model_parts
from comc_sim.controllers.comc.facilitator import Facilitation, through_lane_in_jam_area
from comc_sim.controllers.comc.lanes import MultiLane, courtesy_zone_m
from comc_sim.controllers.comc.merge import Merging
from comc_sim.controllers.comc.platoon import PlatoonDriver
from comc_sim.controllers.comc.queue import RampQueue, place_spacing_m
from comc_sim.controllers.comc.release import (
    feasible,
    merge_area_jammed,
    plan_members,
    platoon_size,
    reach_m,
)
from comc_sim.controllers.comc.state import (
    BEFORE_SC,
    OPEN_PHASES,
    Counters,
    Cycle,
    CyclePhase,
    FacilitatorState,
    Member,
    MemberPhase,
)
from comc_sim.controllers.comc.trips import TripLog
from comc_sim.controllers.names import PAPER_COMC
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.corridor.scenario import CoMCSpec
from comc_sim.planner.inputs import PlannerParams
from comc_sim.planner.model import Plan


class CoMCController:
    """Coordinative Merging Control with a fixed plan (n, v_C, d) from the analytical planner."""

    reported_as = PAPER_COMC
    """The controller name its ``summary.json`` gives (adaptive CoMC's, when it runs as this)."""

    def __init__(
        self,
        plan: Plan,
        params: PlannerParams,
        seed: int,
        settings: CoMCSpec | None = None,
        decision_period_s: float = 0.1,
        border_m: float = 100.0,
        lanes: MultiLane | None = None,
        service_margin: float = 0.0,
    ) -> None:
        """``plan`` from :func:`comc_sim.planner.model.plan_for`; an infeasible plan makes this the base case.

        ``border_m``: trip length left out of the measured section at each end (for ``ramp_delays``).
        ``lanes``: the multi-lane rules (:mod:`.lanes`) on a freeway of more than one lane; ``plan`` is
        then the merge lane's. ``service_margin``: the margin ``plan`` was made with
        (:func:`comc_sim.planner.margin.with_service_margin`), for the summary.
        """
        self.plan = plan
        self.service_margin = service_margin
        self.params = params
        self.seed = seed
        self.appointing = True
        """False: no new cycle is begun (the adaptive controller's re-plan or hand-back, docs/adaptive.md)."""
        self.settings = settings or CoMCSpec()
        self.decision_period_s = decision_period_s
        self.needs = NO_NEEDS
        self.active = plan.feasible
        self.inactive_reason = "" if plan.feasible else f"plan infeasible: {plan.reason}"
        self.cycles: list[Cycle] = []
        self.counters = Counters()
        spacing_m = place_spacing_m(params.length, params.cc0)
        wait_x_m = -plan.wait_position_m if plan.feasible else math.nan
        self.trips = TripLog(border_m)
        self.queue = RampQueue(wait_x_m, spacing_m, self.counters, self.trips.stood)
        if plan.feasible and self.settings.hold_formed_queue:
            self.queue.reach_x_m = -reach_m(plan, params)
        self.facilitation = Facilitation(plan, params, self.settings, seed)
        self._dt_s = decision_period_s
        """The decision step: the longer of SUMO's step and the decision period (set at start)."""
        self.merging = Merging(plan, params, spacing_m, self._dt_s, self.counters)
        self.platoons = PlatoonDriver(plan, params, self.merging, self.counters)
        self.lanes = lanes
        self.merging.hold_lane = lanes is not None
        self._slow_every = max(1, round(self.settings.queue_period_s / decision_period_s))
        self._calls = 0
        self._open: list[Cycle] = []
        self._predicted_early = False
        """The next platoon's completion was predicted before it happened (else: a fallback)."""

    # ---- set-up ------------------------------------------------------------------------------
    def start(self, sim: Facade) -> None:
        """Check that WP and the facilitator's braking fit on the corridor; else say so and stop."""
        self._dt_s = self.merging.dt_s = max(sim.step_length_s(), self.decision_period_s)
        if not self.active:
            return
        geo = sim.geometry()
        self.trips.start(geo)
        p = self.plan
        room_m = geo.ramp_m - p.braking_distance_m
        if p.wait_position_m > room_m:
            raise ConfigError(
                f"waiting position S = {p.wait_position_m:.1f} m plus braking distance "
                f"{p.braking_distance_m:.1f} m does not fit on the {geo.ramp_m:.0f} m ramp "
                f"(allowed S <= {room_m:.1f} m)"
            )
        decel_m = self.facilitation.fit(geo.upstream_m, geo.main_speed_mps)
        if -self.facilitation.decel_x_m > geo.upstream_m:
            raise ConfigError(
                f"speed-change distance d = {p.d_m:.0f} m plus the facilitator's braking {decel_m:.0f} m "
                f"does not fit on the {geo.upstream_m:.0f} m upstream mainline"
            )
        if self.params.d_prime > geo.acc_lane_m + geo.downstream_m:
            raise ConfigError(f"EM at d' = {self.params.d_prime:.1f} m lies beyond the end of the corridor")
        if self.lanes is not None:
            self.lanes.start(
                self.courtesy_zone(geo),
                geo.upstream_m,
                self.params.d_prime,
                self._is_facilitator,
                self._reserve,
            )

    def courtesy_zone(self, geo: CorridorGeometry) -> tuple[float, float] | None:
        """Where courtesy changes are asked for under the plan in force (:func:`.lanes.courtesy_zone_m`)."""
        s = self.settings
        decel_x_m = self.facilitation.decel_x_m
        return courtesy_zone_m(decel_x_m, geo.upstream_m, s.courtesy_zone_m, s.courtesy_zone_lead_m)

    def _reserve(self, veh: str, on: bool) -> None:
        """A courtesy request pending: ``veh`` is not asked to facilitate (the facilitation in force)."""
        self.facilitation.reserve(veh, on)

    def _is_facilitator(self, veh: str) -> bool:
        """Whether ``veh`` is F of a cycle still open."""
        return any(c.facilitator == veh for c in self._open)

    def owns(self, veh: str) -> bool:
        """Whether ``veh`` is the controller's: queued, or F or a member of a cycle still open."""
        if veh in self.queue.vehicles:
            return True
        for cycle in self._open:
            if cycle.facilitator == veh and cycle.facilitator_state is not FacilitatorState.DONE:
                return True
            if any(m.veh == veh and m.phase is not MemberPhase.DONE for m in cycle.members):
                return True
        return False

    @property
    def idle(self) -> bool:
        """No cycle open: the plan may be swapped (:func:`.replan.swap_plan`)."""
        return not self._open

    def place_x_m(self, k: int) -> float:
        """Front-bumper position of queue place k (:meth:`RampQueue.place_x_m`)."""
        return self.queue.place_x_m(k)

    # ---- the decision step ---------------------------------------------------------------------
    def step(self, sim: Facade) -> None:
        """One decision: register arrivals, count and appoint, steer F and the released platoons."""
        if not self.active:
            return
        now = sim.time_s()
        slow = self._calls % self._slow_every == 0
        self._calls += 1
        for veh in sim.left():
            self._forget(veh)
        for veh in sim.departed():
            if not self.merging.mixed and not sim.is_cav(veh):
                self.merging.mixed = True  # mixed traffic: the merge rules of docs/mixed-traffic.md
            if sim.stream(veh) == "ramp":
                self.trips.register(veh, now)
                self.queue.register(sim, veh, self._front_limit())
                sim.mark(veh, Role.HELD)
        if slow:
            appointed = bool(self.cycles) and self.cycles[-1].phase in BEFORE_SC
            # a formed platoon is held where it stands (moving up, W99 creeps for 10-20 s)
            formed = self.queue.waiting(sim) if self.settings.hold_formed_queue else 0
            self.queue.tidy(sim, self._front_limit(), appointed, formed if formed >= self.plan.n else 0)
            waiting = self.queue.waiting(sim)
            if waiting >= self.plan.n:
                self.trips.formed(self.queue.vehicles[:waiting], now)
            if not appointed:
                if self.queue.release_human_head(sim) is not None:
                    self.counters.humans_released += 1
                if self.appointing:
                    self._maybe_appoint(sim, now, waiting)
            self.trips.watch(sim, now)
        for cycle in self._open:
            self._drive(sim, now, cycle, slow)
        if self.lanes is not None:
            self.lanes.step(sim, now, self._open, slow, self._dt_s * self._slow_every)
        self._open = [c for c in self._open if c.phase in OPEN_PHASES]

    def _forget(self, veh: str) -> None:
        """A vehicle has left (teleported or arrived): drop it from the queue, its cycle, its role.

        Counted (``vehicles_lost``) if the controller still held it: a queued vehicle, a member not
        yet handed back, an F before EM (its cycle is called off if it was not yet released).
        """
        lost = self.queue.drop(veh)
        if self.lanes is not None:
            self.lanes.forget(veh)
        for cycle in self._open:
            for m in cycle.members:
                if m.veh == veh and m.phase is not MemberPhase.DONE:
                    self.merging.lost(m)
                    lost = True
            if cycle.facilitator == veh and cycle.facilitator_state is not FacilitatorState.DONE:
                cycle.facilitator_state = FacilitatorState.DONE
                if cycle.phase in BEFORE_SC:
                    cycle.phase = CyclePhase.ABORTED
                lost = True
        self.counters.vehicles_lost += lost

    def _front_limit(self) -> float:
        """How far forward the queue's head may stop: behind the latest platoon's last member.

        Until that member starts it stands where it waited; after, the head may go up to WP.
        """
        for cycle in reversed(self.cycles):
            if cycle.members:
                last = cycle.members[-1]
                return last.x0_m if last.phase is MemberPhase.WAITING else math.inf
        return math.inf

    def _maybe_appoint(self, sim: Facade, now: float, waiting: int) -> None:
        """Steps 2-3: appoint F, ahead of the platoon's completion if it can be predicted.

        With ``anticipate``, :meth:`Facilitation.try_anticipate`. A completion that could not be
        predicted before it happened (a stop refused, a move up not yet predictable) is today's
        rule in effect: F is chosen once n stand, and that is counted (``anticipation_fallbacks``);
        without anticipation, :meth:`Facilitation.try_appoint` once n are waiting.
        """
        if len(self.queue.vehicles) < self.plan.n:
            return  # fewer than n registered: neither predicted nor waiting can reach n
        cycle: Cycle | None = None
        p = self.params
        times: list[float] = []
        if self.settings.anticipate:
            times = self.queue.stand_times(sim, now, p.v_r, p.a_max, STOP_APPROACH_DECEL_MPS2)
        if len(times) >= self.plan.n:
            self._predicted_early = self._predicted_early or waiting < self.plan.n
            cycle = self.facilitation.try_anticipate(sim, now, times, waiting, len(self.cycles))
            if cycle is not None and not self._predicted_early:
                # the completion was only known once it had happened: today's count rule, in effect
                cycle.anticipated = False
                self.counters.anticipation_fallbacks += 1
        elif waiting >= self.plan.n:
            cycle = self.facilitation.try_appoint(sim, now, waiting, len(self.cycles))
            if cycle is not None and self.settings.anticipate:
                self.counters.anticipation_fallbacks += 1
        if cycle is not None:
            self._predicted_early = False
            self.cycles.append(cycle)
            self._open.append(cycle)
            sim.mark(cycle.facilitator, Role.FACILITATOR)
            if self.lanes is not None:
                self.lanes.appointed(sim, cycle)

    def _drive(self, sim: Facade, now: float, cycle: Cycle, slow: bool) -> None:
        """Steps 3-5 for one cycle, by its phase."""
        dt = self._dt_s
        if cycle.phase in BEFORE_SC and self.facilitation.approach_sc(sim, now, dt, cycle):
            self._at_sc(sim, now, cycle)
        if cycle.phase is CyclePhase.RELEASED:
            self.facilitation.watch_mainline(sim, now, dt, cycle)
            self.platoons.steer(sim, now, dt, cycle, slow)
            f_done = cycle.facilitator_state is FacilitatorState.DONE
            if f_done and all(m.phase is MemberPhase.DONE for m in cycle.members):
                cycle.phase = CyclePhase.FINISHED

    def _at_sc(self, sim: Facade, now: float, cycle: Cycle) -> None:
        """Step 4: F passes SC: release the platoon that fits, or call the cycle off."""
        cycle.standing_at_sc = waiting = self.queue.waiting(sim)
        if cycle.anticipated and waiting < self.plan.n:
            self.counters.anticipation_short += 1
        jammed = merge_area_jammed(through_lane_in_jam_area(sim), self.plan.v_c_mps)
        if self.merging.late_pending and not jammed:
            # an earlier cycle's members still wait to merge late: a new platoon would meet them,
            # or the late mergers would take its gap from standstill ahead of it (docs/controller.md)
            self.counters.late_merge_call_offs += 1
            if self.settings.late_merge_gap:
                self._gap_for_late_mergers(sim, cycle)
                return
            jammed = True
        members = [] if jammed else self._platoon_that_fits(sim, now, cycle, waiting)
        if not members:  # no room ahead of F: the cooperation is called off, nobody is released
            self.facilitation.call_off(sim, cycle)
            return
        cycle.phase = CyclePhase.RELEASED
        cycle.members = members
        for member in members:
            sim.mark(member.veh, Role.MEMBER)
        humans = [j for j, m in enumerate(members) if not sim.is_cav(m.veh)]
        for m in members[humans[0] :] if humans else []:
            m.self_driving = True  # from the first human-driven member on, the platoon drives itself
        self.queue.pop_front(len(members))  # the queue moves up from the next queue period on
        self.trips.released(members, cycle.index, cycle.sc_time_s)
        self.facilitation.chain(sim, cycle)

    def _gap_for_late_mergers(self, sim: Facade, cycle: Cycle) -> None:
        """F makes its gap as planned, to EM, and nobody is released: the late mergers may take it.

        No platoon follows F at h_C, so F keeps the safe speed: v_C caps W99's speed and F brakes as
        hard as a late merger changing in ahead of it makes it (as after a chain-guard intervention).
        """
        self.counters.late_merge_gaps += 1
        cycle.late_merge_gap = True
        cycle.phase = CyclePhase.RELEASED
        sim.cap_speed(cycle.facilitator)
        cycle.facilitator_state = FacilitatorState.SAFE

    def _platoon_that_fits(self, sim: Facade, now: float, cycle: Cycle, waiting: int) -> list[Member]:
        """The waiting vehicles that fit into the gap F's leader will leave at MP, planned.

        :func:`release.platoon_size` says how many; the platoon is made smaller until its planned
        trajectories are within a_max and keep CC0 apart (:func:`release.feasible`): a platoon of
        more than n, or one held where it stood behind WP; none, and the cycle is called off.
        """
        cycle.predicted_gap_s = cycle.f_mp_planned_s - cycle.leader_mp_expected_s
        size = platoon_size(
            self.plan,
            self.settings.extra_members,
            waiting,
            None if cycle.facilitator_leader is None else cycle.predicted_gap_s,
            cycle.leader_speed_mps,
        )
        members = self._plan(sim, now, cycle, size) if size else []
        while size > 0 and not feasible(members, self.plan, self.params, now):
            size -= 1
            members = self._plan(sim, now, cycle, size) if size else []
        return members

    def _plan(self, sim: Facade, now: float, cycle: Cycle, size: int) -> list[Member]:
        """Planned trajectories of the first ``size`` queued vehicles, from where they stand."""
        vehicles = self.queue.vehicles[:size]
        xs = [sim.x_m(veh) for veh in vehicles]
        return plan_members(vehicles, xs, cycle.f_mp_planned_s, now, self._dt_s, self.plan)

    # ---- results -----------------------------------------------------------------------------
    def tables(self) -> dict[str, pd.DataFrame]:
        """The ``cycles`` table (plan against execution for every merging cycle) and ``ramp_delays``."""
        delays = results.ramp_delays_table(self.trips)
        return {"cycles": results.cycles_table(self.plan, self.cycles, delays), "ramp_delays": delays}

    def summary(self) -> dict[str, object]:
        """CoMC figures for ``summary.json`` (and the multi-lane rules' on more than one lane)."""
        lanes = self.lanes.summary() if self.lanes is not None else {}
        return lanes | {"service_margin": self.service_margin} | results.summary(
            self.plan,
            self.cycles,
            self.counters,
            len(self.queue.vehicles),
            self.active,
            self.inactive_reason,
            results.ramp_delays_table(self.trips),
            model_parts(self.plan, self.params),
            self.settings.shockwave_policy,
            self.reported_as,
        )
