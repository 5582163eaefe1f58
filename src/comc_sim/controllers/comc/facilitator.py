"""Steps 2-3 on the mainline: appointing F with pass-on, F's braking to v_C at SC, watching MP and EM."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from comc_sim.controllers.base import Facade
from comc_sim.controllers.comc.anticipation import (
    APPOINT_LEAD_S,
    CHOICE_WINDOW_S,
    READY_MARGIN_S,
    Candidate,
    choose,
    formation_time_s,
    gap_admits,
    sc_passage_s,
    standing_by,
)
from comc_sim.controllers.comc.release import JAM_AREA_M
from comc_sim.controllers.comc.spacing import ShockwaveSpacing
from comc_sim.controllers.comc.state import Cycle, CyclePhase, FacilitatorState, crossing_time
from comc_sim.corridor.scenario import CoMCSpec
from comc_sim.planner.inputs import PlannerParams
from comc_sim.planner.model import Plan

MP_WINDOW_S = 1.5
"""F, its leader and the members are watched this long around their planned passage of MP (s)."""

MIN_SPEED_MPS = 1.0
"""Speeds below this count as this when predicting a passage time (m/s)."""


def needed_headway_s(plan: Plan, params: PlannerParams) -> float:
    """Headway ahead of F that leaves room for the whole platoon: G_require - (d / v_C - d / v_O).

    The created gap is the headway ahead of F plus d / v_C - d / v_O (eq. 23); the plan counts on
    a headway of h_O, which only about a third of Poisson headways reach.
    """
    return plan.g_require_s - (plan.d_m / plan.v_c_mps - plan.d_m / params.v_o)


class Facilitation:
    """Who facilitates each cycle, and how F is driven from its appointment to EM."""

    def __init__(self, plan: Plan, params: PlannerParams, settings: CoMCSpec, seed: int) -> None:
        """``seed``: the run's seed (the acceptance draws come from a stream of their own)."""
        self.plan = plan
        self.params = params
        self.settings = settings
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, 0xC03C]))
        self._appointed_ever: set[str] = set()
        self._reserved: set[str] = set()
        """Vehicles not to be asked now (:meth:`reserve`)."""
        self.spacing = ShockwaveSpacing(settings.shockwave_policy, plan.t_sw_s if plan.feasible else 0.0)
        """Constraint b at run time (:mod:`.spacing`)."""
        self.sc_x_m = -plan.d_m if plan.feasible else math.nan
        self.decel_x_m = math.nan
        """Where F must begin to brake at the latest (set by :meth:`fit`)."""

    def fit(self, upstream_m: float, main_speed_mps: float) -> float:
        """Place F's braking point; return how far upstream of MP it lies (m)."""
        p = self.plan
        decel_m = max(0.0, (main_speed_mps**2 - p.v_c_mps**2) / (2 * self.settings.facilitator_decel_mps2))
        self.decel_x_m = self.sc_x_m - decel_m
        return decel_m

    def try_appoint(self, sim: Facade, now: float, waiting: int, index: int) -> Cycle | None:
        """Steps 2-3: appoint F for a platoon of ``waiting``; a refusal passes the request on.

        Candidates are the mainline vehicles still upstream of the point where F must begin to
        brake, whose passage of SC keeps constraint b (at run time, ``shockwave_gap``, :mod:`.spacing`);
        they are offered the request in the order they will reach SC, passing over one whose
        headway ahead is too short for the whole platoon (:func:`needed_headway_s`).
        """
        earliest_sc_s = self.spacing.earliest_s()
        geo = sim.geometry()
        if now + (self.sc_x_m + geo.upstream_m) / geo.main_speed_mps < earliest_sc_s:
            return None  # every vehicle now on the mainline would pass SC too soon after the last release
        candidates: list[str] = []
        # Scanned from the upstream end (only the few vehicles there are read).
        for veh in sim.approaching("main"):
            x = sim.x_m(veh)
            sc_eta_s = now + (self.sc_x_m - x) / max(sim.speed_mps(veh), MIN_SPEED_MPS)
            if x >= self.decel_x_m or sc_eta_s < earliest_sc_s:
                break
            if veh not in self._appointed_ever and veh not in self._reserved and sim.is_cav(veh):  # CAVs only
                candidates.append(veh)
        declined: list[str] = []
        needed_s = needed_headway_s(self.plan, self.params)
        for veh in reversed(candidates):
            ahead = sim.leader(veh)
            if ahead is not None:
                headway_s = (ahead[1] + self.params.length) / max(sim.speed_mps(veh), MIN_SPEED_MPS)
                if headway_s < needed_s:
                    continue
            if self._accepts(veh):
                return Cycle(
                    index=index,
                    appointed_s=now,
                    facilitator=veh,
                    declined=declined,
                    waiting_at_appointment=waiting,
                )
            declined.append(veh)
        return None

    def reserve(self, veh: str, reserved: bool = True) -> None:
        """``veh`` is not asked to facilitate while reserved (a vehicle asked for a courtesy change)."""
        if reserved:
            self._reserved.add(veh)
        else:
            self._reserved.discard(veh)

    def _accepts(self, veh: str) -> bool:
        """Ask ``veh`` (once in a run): it accepts with ``acceptance_probability``."""
        self._appointed_ever.add(veh)
        return bool(self._rng.random() < self.settings.acceptance_probability)

    def try_anticipate(
        self, sim: Facade, now: float, stand_times: list[float], waiting: int, index: int
    ) -> Cycle | None:
        """Steps 2-3 anticipated: appoint the F that will pass SC as the platoon completes.

        ``stand_times`` are the queue's predicted standing times, front first (at least n). The
        platoon is ready at the latest of the first n (plus ``READY_MARGIN_S`` while still ahead),
        and not before constraint b allows; upcoming mainline vehicles are ranked by
        :func:`anticipation.choose` on their predicted passage of SC and the gap ahead of them. The
        first in that order is appointed once it is ``APPOINT_LEAD_S`` from its braking point;
        until then the choice is revised on every queue call.
        """
        p = self.plan
        formed_s = formation_time_s(stand_times, p.n)
        if formed_s is None:
            return None
        ready_s = max(formed_s + READY_MARGIN_S if formed_s > now else now, self.spacing.earliest_s())
        upcoming = self._upcoming(sim, now, ready_s)
        to_braking_s = {veh: to_braking for veh, *_, to_braking in upcoming}
        if all(t > APPOINT_LEAD_S for t in to_braking_s.values()):
            return None  # whoever came first would not be appointed yet: no need to rank them
        most = p.n + self.settings.extra_members
        candidates = [
            Candidate(
                veh, sc_s, self._admits(sim, veh, v), min(most, max(p.n, standing_by(stand_times, sc_s)))
            )
            for veh, sc_s, v, _ in upcoming
        ]
        order = choose(candidates, ready_s, p.n)
        if not order or to_braking_s[order[0].veh] > APPOINT_LEAD_S:
            return None
        declined: list[str] = []
        for c in order:
            if self._accepts(c.veh):
                return Cycle(
                    index=index,
                    appointed_s=now,
                    facilitator=c.veh,
                    declined=declined,
                    waiting_at_appointment=waiting,
                    anticipated=True,
                    predicted_formed_s=formed_s,
                    predicted_sc_s=c.sc_s,
                    expected_size=c.expected,
                )
            declined.append(c.veh)
        return None

    def _upcoming(self, sim: Facade, now: float, ready_s: float) -> list[tuple[str, float, float, float]]:
        """(id, predicted SC passage, speed, time to its braking point) of the upcoming mainline vehicles.

        Those that can still brake for SC and pass it from ``ready_s`` to ``CHOICE_WINDOW_S`` plus a
        minute later, never appointed before.
        """
        p, a_f, sc_x_m = self.plan, self.settings.facilitator_decel_mps2, self.sc_x_m
        horizon_s = ready_s + CHOICE_WINDOW_S + 60.0
        out: list[tuple[str, float, float, float]] = []
        x_m, speed_mps, appointed, reserved = sim.x_m, sim.speed_mps, self._appointed_ever, self._reserved
        for veh in sim.approaching("main"):  # upstream first: passages of SC ever sooner
            x, v = x_m(veh), speed_mps(veh)
            to_braking_s = self._to_braking_s(sim, veh, x, v)
            if to_braking_s < 0:
                break  # this one, and every one further downstream, is too late to brake for SC
            sc_s = sc_passage_s(now, x, v, sc_x_m, p.v_c_mps, a_f)
            if sc_s < ready_s:
                break
            if sc_s > horizon_s or veh in appointed or veh in reserved or not sim.is_cav(veh):  # CAVs only
                continue
            out.append((veh, sc_s, v, to_braking_s))
        return out

    def _admits(self, sim: Facade, veh: str, v: float) -> int:
        """How many members the gap ahead of ``veh`` (at speed ``v``) admits (:func:`gap_admits`)."""
        p = self.plan
        ahead = sim.leader(veh)
        if ahead is None:
            return p.n + self.settings.extra_members
        headway_s = (ahead[1] + self.params.length) / max(v, MIN_SPEED_MPS)
        return gap_admits(
            headway_s, p.d_m, p.v_c_mps, self.params.v_o, p.g_require_s - p.n * p.h_c_s, p.h_c_s
        )

    def _to_braking_s(self, sim: Facade, veh: str, x: float | None = None, v: float | None = None) -> float:
        """Time (s) until ``veh`` must begin to brake at ``facilitator_decel_mps2`` to reach v_C at SC."""
        x = sim.x_m(veh) if x is None else x
        v = max(sim.speed_mps(veh) if v is None else v, MIN_SPEED_MPS)
        braking_m = max(0.0, (v * v - self.plan.v_c_mps**2) / (2 * self.settings.facilitator_decel_mps2))
        return (self.sc_x_m - x - braking_m) / v

    def approach_sc(self, sim: Facade, now: float, dt: float, cycle: Cycle) -> bool:
        """Step 3: F brakes at ``facilitator_decel_mps2`` to reach v_C exactly at SC.

        True in the step in which F passes SC: it then holds v_C, and its passage (interpolated
        within the step), its planned passages of MP and EM, and its leader are recorded.
        """
        p, f = self.plan, cycle.facilitator
        x_f = sim.x_m(f)
        if cycle.phase is CyclePhase.APPOINTED:
            v_f = sim.speed_mps(f)
            to_sc = self.sc_x_m - x_f
            braking_m = (v_f**2 - p.v_c_mps**2) / (2 * self.settings.facilitator_decel_mps2)
            if to_sc - v_f * dt <= braking_m:  # brake now, or the next step would be too late
                # A linear speed change that covers exactly the distance left to SC: v_C at SC.
                if v_f > p.v_c_mps and to_sc > 0:
                    sim.slow_down(f, p.v_c_mps, 2 * to_sc / (v_f + p.v_c_mps))
                cycle.phase = CyclePhase.BRAKING
        t_sc = crossing_time(now, dt, cycle.last_f_x_m, x_f, self.sc_x_m)
        cycle.last_f_x_m = x_f
        if t_sc is None:
            return False
        sim.set_speed(f, p.v_c_mps)
        cycle.sc_speed_mps = sim.speed_mps(f)
        cycle.sc_time_s = t_sc
        cycle.f_mp_planned_s = t_sc + p.d_m / p.v_c_mps
        cycle.f_em_s = t_sc + (p.d_m + self.params.d_prime) / p.v_c_mps
        self.spacing.released(t_sc)
        leader = sim.leader(f)
        if leader is not None:
            cycle.facilitator_leader = leader[0]
            x_l = x_f + leader[1] + self.params.length
            v_l = max(sim.speed_mps(leader[0]), 0.1)
            cycle.last_leader_x_m, cycle.leader_speed_mps = x_l, v_l
            cycle.leader_mp_expected_s = now - x_l / v_l  # at its present speed
        return True

    def call_off(self, sim: Facade, cycle: Cycle) -> None:
        """No room ahead of F, or the merge area jammed: nobody is released, F drives on freely."""
        cycle.phase = CyclePhase.ABORTED
        sim.set_speed(cycle.facilitator, None)
        cycle.facilitator_state = FacilitatorState.DONE

    def chain(self, sim: Facade, cycle: Cycle) -> None:
        """F holds v_C exactly, without the safe speed, as the platoon does (to EM)."""
        sim.set_safe_speed(cycle.facilitator, False)
        cycle.facilitator_state = FacilitatorState.CHAINED

    def watch_mainline(self, sim: Facade, now: float, dt: float, cycle: Cycle) -> None:
        """Record F's and its leader's passage of MP (near the planned times); hand F back at EM."""
        if cycle.facilitator_state is not FacilitatorState.DONE:
            if now >= cycle.f_em_s:
                sim.set_speed(cycle.facilitator, None)
                if cycle.facilitator_state in (FacilitatorState.CHAINED, FacilitatorState.SAFE):
                    sim.set_safe_speed(cycle.facilitator, True)
                cycle.facilitator_state = FacilitatorState.DONE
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


def through_lane_in_jam_area(sim: Facade) -> Iterator[tuple[float, float]]:
    """(x m, speed m/s) of the through-lane vehicles in ``JAM_AREA_M``, downstream-first, read lazily."""
    for stream in ("main", "ramp"):
        for veh in sim.vehicles(stream):
            x = sim.x_m(veh)
            if x > JAM_AREA_M[1]:
                continue
            if x < JAM_AREA_M[0]:
                break  # downstream-first: the rest are further upstream
            if sim.on_acceleration_lane(veh) or (stream == "ramp" and x < 0):
                continue
            yield x, sim.speed_mps(veh)
