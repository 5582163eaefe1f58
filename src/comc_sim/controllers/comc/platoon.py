"""Steps 4-5 for the released members: launch, ramp gap guard, merge, hand-back at EM, the chain guard."""

from __future__ import annotations

import math

from comc_sim.controllers.base import Facade, LaneChanges
from comc_sim.controllers.comc.facilitator import MP_WINDOW_S
from comc_sim.controllers.comc.guards import (
    CHAIN_CLOSING_MPS,
    chain_gap_ok,
    classify_ahead,
    may_wait,
    ramp_gap_ok,
    shed_speed_mps,
)
from comc_sim.controllers.comc.merge import Merging, to_safe_speed
from comc_sim.controllers.comc.release import launch
from comc_sim.controllers.comc.state import (
    MOVING,
    ON_PLAN,
    Ahead,
    Counters,
    Cycle,
    FacilitatorState,
    Member,
    MemberPhase,
    crossing_time,
)
from comc_sim.planner.inputs import PlannerParams
from comc_sim.planner.model import Plan


class PlatoonDriver:
    """Drives every released member of a cycle from its start to EM, and guards the chain."""

    def __init__(self, plan: Plan, params: PlannerParams, merging: Merging, counters: Counters) -> None:
        """``merging`` carries out the members' lane changes."""
        self.plan = plan
        self.params = params
        self.merging = merging
        self._counters = counters

    def steer(self, sim: Facade, now: float, dt: float, cycle: Cycle, slow: bool) -> None:
        """Launch each member on its planned trajectory, merge it, hand it back at EM.

        Members are read only where it matters (around MP, on the acceleration lane, behind a
        member no longer held on its plan) and on the ``slow`` calls, when the ramp gap guard
        compares each with the member ahead. Past MP the members and F form a chain holding v_C,
        watched by :meth:`guard_chain`.
        """
        v_c = self.plan.v_c_mps
        em_after_s = self.params.d_prime / v_c  # from the planned passage of MP to EM
        ahead_x = math.inf  # fresh position of the member ahead on the ramp lane, for the gap guard
        ahead_loose = False  # the member ahead in the lane (ramp, acceleration lane) is not held on its plan
        looking = False  # a member ahead is on the acceleration lane, still looking for the gap
        members = cycle.members
        while cycle.live_from < len(members) and members[cycle.live_from].phase is MemberPhase.DONE:
            cycle.live_from += 1
        for m in members[cycle.live_from :]:
            phase = m.phase  # read again below only after a call that may change it
            if phase is MemberPhase.DONE:
                continue
            if phase is MemberPhase.WAITING:
                if now + 0.5 * dt < m.start_s:
                    ahead_x, ahead_loose = m.x0_m, False
                    continue
                if m.self_driving:  # a human-driven member, or one behind it: let go, not steered
                    sim.release(m.veh)
                    sim.set_lane_changes(m.veh, LaneChanges.DEFAULT)
                    m.phase = MemberPhase.DONE
                    continue
                self._launch(sim, now, dt, m)
                phase = m.phase
            moving = phase in MOVING
            if moving:
                needs_x = (
                    slow or now >= m.mp_target_s - MP_WINDOW_S or ahead_loose or phase is MemberPhase.SHEDDING
                )
            else:  # merged members leave control at a known time; late ones keep trying to merge
                needs_x = phase is MemberPhase.LATE_MERGE
            if needs_x:
                x = sim.x_m(m.veh)
                if math.isnan(x):  # teleported by SUMO (stuck too long): out of control, counted
                    self.merging.lost(m)
                    continue
                t_mp = crossing_time(now, dt, m.last_x_m, x, 0.0)
                if t_mp is not None:
                    m.mp_time_s, m.mp_speed_mps = t_mp, sim.speed_mps(m.veh)
                m.last_x_m = m.x_est_m = x
            if moving:
                if phase is MemberPhase.ACCELERATING and now >= m.accel_end_s - 1e-9:
                    sim.set_speed(m.veh, v_c)  # at MP (or sooner): hold v_C (eq. 18) to EM
                    m.phase = MemberPhase.CRUISING
                if needs_x:
                    if m.x_est_m < 0:
                        self._guard_ramp(sim, m, ahead_x, ahead_loose)
                    elif m.phase is MemberPhase.SHEDDING:  # at MP: W99 takes over, closing speed shed
                        to_safe_speed(sim, m)
                        sim.set_speed(m.veh, v_c)
                        m.phase = MemberPhase.CRUISING
                    ahead_x = m.x_est_m
                    if m.x_est_m >= 0:
                        self.merging.merge(sim, m, front=not looking)
                else:
                    ahead_x = math.inf
                if m.phase in MOVING:  # still in the lane (not merged or missed in this step)
                    ahead_loose = m.safe_speed or m.phase not in ON_PLAN
                    looking = looking or m.x_est_m >= 0
            elif phase is MemberPhase.MERGED and now >= m.mp_target_s + em_after_s:
                sim.set_speed(m.veh, None)  # at EM: back to normal driving
                to_safe_speed(sim, m)
                if self.merging.hold_lane:
                    sim.set_lane_changes(m.veh, LaneChanges.DEFAULT)
                m.phase = MemberPhase.DONE
            elif phase is MemberPhase.LATE_MERGE:
                self.merging.merge_late(sim, m)
                if m.phase is MemberPhase.LATE_MERGE:  # still on the acceleration lane, under W99
                    ahead_x, ahead_loose = math.inf, True
        self.guard_chain(sim, cycle, slow)

    def _launch(self, sim: Facade, now: float, dt: float, m: Member) -> None:
        """Start a member's constant acceleration (:func:`release.launch`) without the safe speed."""
        m.accel_mps2, duration_s = launch(m, now, dt, self.plan.v_c_mps)
        sim.release(m.veh)
        sim.set_safe_speed(m.veh, False)
        sim.set_acceleration(m.veh, m.accel_mps2, duration_s)
        m.accel_end_s = now + duration_s
        m.phase = MemberPhase.ACCELERATING

    def _guard_ramp(self, sim: Facade, m: Member, ahead_x: float, ahead_loose: bool) -> None:
        """On the ramp: hand a member to SUMO's safe car-following if it is closer than planned.

        Behind the member ahead, closer than CC0 + 0.5 s v. The front member of a platoon (none
        ahead) behind a vehicle that is not of its platoon but still on the ramp: a human-driven
        vehicle let go alone, or the self-driving part of the platoon before, slower than planned.
        There the chain guard's rule applies (the closing speed counts): the CAV head of a 2B
        platoon at 20 % CAVs ran into the self-driving tail of the one before on the ramp at 24
        against 15 m/s (seed 1, t = 849.6 s). Behind a member no longer held on its plan
        (``ahead_loose``: it missed the gap, or a guard let it go) the member sheds its closing
        speed by command (:meth:`_shed`).
        """
        if m.safe_speed:
            return
        if ahead_loose or m.phase is MemberPhase.SHEDDING:
            self._shed(sim, m)
            return
        if math.isinf(ahead_x):
            found = sim.leader(m.veh)
            if found is None or not sim.x_m(found[0]) < 0:
                return  # nobody on the ramp ahead: past MP, the merge and chain rules watch
            speed, leader_speed = sim.speed_mps(m.veh), sim.speed_mps(found[0])
            if not chain_gap_ok(speed, leader_speed, found[1], self.params):
                m.guarded = True
                self._counters.guard_interventions += 1
                to_safe_speed(sim, m)
            return
        gap = ahead_x - self.params.length - m.x_est_m
        if not ramp_gap_ok(gap, sim.speed_mps(m.veh), self.params):
            m.guarded = True
            self._counters.guard_interventions += 1
            to_safe_speed(sim, m)

    def _shed(self, sim: Facade, m: Member) -> None:
        """On the ramp behind a vehicle not held on its plan: keep at most :func:`guards.shed_speed_mps`.

        SUMO's safe speed cannot be given back on the ramp (it would brake the member to the ramp's
        limit), so the member stays without it, off its plan (``SHEDDING``, a guard intervention),
        commanded each step to the speed from which it sheds its closing speed onto its leader; at
        MP W99 takes over (:meth:`steer`). It speeds up only to its leader's speed: the rule's
        square root is stiff at the following distance, and a member allowed to speed up into the
        room it had just made alternated between -2.75 and +0.5 m/s^2 step by step (2C, seed 4,
        t = 5600 s). Closer than CC0 + 0.5 s v it is handed to the safe speed at once, as the gap
        guard does.
        """
        found = sim.leader(m.veh)
        speed = sim.speed_mps(m.veh)
        if found is None:
            target = self.plan.v_c_mps
        elif not ramp_gap_ok(found[1], speed, self.params):
            m.guarded = True
            self._counters.guard_interventions += 1
            to_safe_speed(sim, m)
            return
        else:  # no faster than the rule, and no faster than now unless the leader is
            leader_mps = sim.speed_mps(found[0])
            shed_mps = shed_speed_mps(leader_mps, found[1], self.plan.v_c_mps, self.params)
            target = min(self.plan.v_c_mps, shed_mps, max(speed, leader_mps))
        if m.phase is not MemberPhase.SHEDDING:
            if target >= speed - CHAIN_CLOSING_MPS:
                return  # nothing to shed yet: it stays on its plan
            m.phase, m.guarded = MemberPhase.SHEDDING, True
            self._counters.guard_interventions += 1
        sim.set_speed(m.veh, target)

    def guard_chain(self, sim: Facade, cycle: Cycle, slow: bool) -> None:
        """Past MP, watch the chain of members and F that hold v_C without W99's safe speed.

        The chain, front to back, is the members past MP, then F (from SC). A chain vehicle whose
        leader is the chain vehicle just ahead of it, itself holding v_C, keeps its gap, and one
        with nothing slower within ``guards.CHAIN_CLEAR_M`` cannot close in within half a second:
        they are checked on the ``slow`` calls only. Every other one is checked each step and
        handed back to W99 when it closes in on a slower vehicle (:func:`guards.chain_gap_ok`); the
        one behind it then closes in on it and follows a step later (``chain_interventions``).
        """
        pred: str | None = None
        pred_held = False
        for m in cycle.members[cycle.live_from :]:
            phase = m.phase
            if (phase not in MOVING and phase is not MemberPhase.MERGED) or m.x_est_m < 0:
                continue
            held = not m.safe_speed
            if held and (slow or not may_wait(m.ahead, pred_held)):
                m.ahead, ok = self._chain_check(sim, m.veh, pred if pred_held else None)
                if not ok:
                    m.guarded = True
                    self._counters.chain_interventions += 1
                    to_safe_speed(sim, m)
                    held = False
            pred, pred_held = m.veh, held
        if cycle.facilitator_state is FacilitatorState.CHAINED:
            leading = pred if pred_held else None
            if slow or not may_wait(cycle.f_ahead, pred_held):
                cycle.f_ahead, ok = self._chain_check(sim, cycle.facilitator, leading)
                if not ok:
                    self._counters.chain_interventions += 1
                    cycle.facilitator_state = FacilitatorState.SAFE
                    sim.cap_speed(cycle.facilitator)  # W99 brakes as hard as it must, v_C its cap

    def _chain_check(self, sim: Facade, veh: str, held_ahead: str | None) -> tuple[Ahead, bool]:
        """(what is ahead, may keep holding v_C) for the chain vehicle ``veh``.

        ``held_ahead`` is the chain vehicle just ahead, if it is still held at v_C.
        """
        found = sim.leader(veh)
        if found is None:
            return Ahead.CLEAR, True
        if found[0] == held_ahead:
            return Ahead.CHAIN, True
        speed, leader_speed = sim.speed_mps(veh), sim.speed_mps(found[0])
        return classify_ahead(found[1], speed, leader_speed), chain_gap_ok(
            speed, leader_speed, found[1], self.params
        )
