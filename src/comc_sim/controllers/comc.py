"""The CoMC controller: the five steps of Section II-A, executed through the controller facade.

1. Ramp vehicles stop at the waiting position WP, S metres upstream of MP (eq. 17), and register.
2. When n are waiting (and at least T_sw has passed since the last cooperation began, constraint
   b), the control centre appoints the facilitating vehicle F: the next mainline vehicle that can
   still reach v_C by the speed-change position SC, d upstream of MP.
3. F accepts (with probability ``acceptance_probability``; otherwise the request passes to the
   next vehicle), decelerates to v_C by SC and holds v_C to EM, d' past MP. Its followers react
   through the car-following model only.
4. When F passes SC the platoon is released: each member follows a constant-acceleration
   trajectory from its standing position that reaches MP at v_C, member j at
   T_F - (n - j) h_C, where T_F = t_SC + d / v_C is F's arrival at MP (eqs. 15-16).
5. The members merge into the created gap on the acceleration lane, hold v_C to EM and then
   drive normally.

The controller only talks to :class:`~comc_sim.controllers.base.Facade`, so it runs against the
real SUMO and against a fake alike.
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
from comc_sim.scenario import PlannerParams

LC_MODE_NONE = 0
"""SUMO lane-change mode: no lane changes at all (ramp vehicles before their merge)."""

LC_MODE_MERGE = 256
"""SUMO lane-change mode for the commanded merge: follow the TraCI request, avoid immediate
collisions (bits 8-9 = 1), no strategic, cooperative, speed-gain or keep-right changes of its own."""

LC_MODE_DEFAULT = 1621
"""SUMO's default lane-change mode, given back after the merge or when a merge fails."""

SPEED_MODE_TRAJECTORY = 30
"""SUMO speed mode of a released member until it has merged: acceleration and deceleration limits,
right of way, but not the car-following model's safe speed (bit 0), which would re-impose W99's
own following behaviour on the planned platoon. The controller keeps its own gap guard instead."""

SPEED_MODE_DEFAULT = 31
"""SUMO's default speed mode (all checks), given back once a member is on the through lane."""

GUARD_GAP_M = 1.0
"""Net gap to the vehicle ahead below which the gap guard stops a member from closing in (m)."""

GUARD_TIME_S = 1.0
"""Time the gap guard gives a member to close its excess gap (s): v <= v_lead + (gap - 1 m) / 1 s."""

STOPPED_MPS = 0.1
"""Speed under which a ramp vehicle counts as waiting (m/s)."""

MERGE_REQUEST_S = 5.0
"""How long a commanded lane change stays requested (s)."""

MERGE_GIVE_UP_BEFORE_END_M = 5.0
"""A member still on the acceleration lane this close to its end has failed to merge (m)."""


@dataclass(frozen=True)
class CoMCSettings:
    """Execution settings the paper leaves open (defaults chosen and documented here)."""

    acceptance_probability: float = 1.0
    """Probability that an appointed mainline vehicle accepts; a refusal passes the request on."""
    facilitator_decel_mps2: float = 1.0
    """Deceleration of F from its speed to v_C, finished at SC (the model treats it as a step)."""
    queue_period_s: float = 0.5
    """Period of the queue tasks (hold, braking into the queue, counting, appointing), in s; F and
    the released platoon are steered at every decision (0.1 s)."""


@dataclass
class Member:
    """One platoon member and its commanded trajectory."""

    veh: str
    index: int
    x0_m: float
    """Standing position at release (front bumper, relative to MP)."""
    start_s: float
    """Time it starts to accelerate."""
    accel_mps2: float
    mp_target_s: float
    """Planned arrival at MP."""
    mp_time_s: float = math.nan
    mp_speed_mps: float = math.nan
    merge_x_m: float = math.nan
    merge_requested: bool = False
    failed: bool = False
    done: bool = False
    last_x_m: float = math.nan

    def x_nominal(self, t_s: float, v_c: float) -> float:
        """Planned position at time ``t_s``: standing, accelerating at ``accel_mps2``, then at v_C."""
        if t_s <= self.start_s:
            return self.x0_m
        if t_s <= self.mp_target_s:
            return self.x0_m + 0.5 * self.accel_mps2 * (t_s - self.start_s) ** 2
        return (t_s - self.mp_target_s) * v_c


Phase = Literal["appointed", "released", "finished", "aborted"]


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
    sc_speed_mps: float = math.nan
    f_mp_planned_s: float = math.nan
    f_mp_time_s: float = math.nan
    leader_mp_time_s: float = math.nan
    f_done: bool = False
    members: list[Member] = field(default_factory=list)
    last_f_x_m: float = math.nan
    last_leader_x_m: float = math.nan
    leader_past_mp: bool = False


def mean_or_nan(values: list[float]) -> float:
    """Mean of the finite values, NaN if there are none (a cycle still under way)."""
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def crossing_time(t_s: float, dt_s: float, x_prev: float, x_now: float, at: float) -> float | None:
    """Time at which a position moving from ``x_prev`` (at t - dt) to ``x_now`` (at t) passed ``at``."""
    if math.isnan(x_prev) or not (x_prev < at <= x_now):
        return None
    return t_s - dt_s + dt_s * (at - x_prev) / (x_now - x_prev)


class CoMCController:
    """Coordinative Merging Control with a fixed plan (n, v_C, d) from the analytical planner."""

    def __init__(
        self,
        plan: Plan,
        params: PlannerParams,
        seed: int,
        settings: CoMCSettings | None = None,
        decision_period_s: float = 0.1,
    ) -> None:
        """``plan`` from :func:`comc_sim.planner.plan_for`; an infeasible plan makes this the base case."""
        self.plan = plan
        self.settings = settings or CoMCSettings()
        self.d_prime_m = params.d_prime
        self.vehicle_length_m = params.length
        self.cc0_m = params.cc0
        self.cc1_s = params.cc1
        self.braking_mps2 = params.b
        self._approaching: set[str] = set()
        self._slow_every = max(1, round(self.settings.queue_period_s / decision_period_s))
        self._calls = 0
        self._ramp: list[str] = []
        self._active: list[Cycle] = []
        self.decision_period_s = decision_period_s
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, 0xC03C]))
        self.active = plan.feasible
        self.inactive_reason = "" if plan.feasible else f"plan infeasible: {plan.reason}"
        self.cycles: list[Cycle] = []
        self._members: dict[str, Member] = {}
        self._held: set[str] = set()
        self._seen_ramp: set[str] = set()
        self._appointed_ever: set[str] = set()
        self._last_release_s = -math.inf
        self._wait_x_m = -plan.wait_position_m if plan.feasible else math.nan
        self._sc_x_m = -plan.d if plan.feasible else math.nan
        self._decel_x_m = math.nan

    # ---- set-up ------------------------------------------------------------------------------
    def start(self, sim: Facade) -> None:
        """Check that WP and the facilitator's braking fit on the corridor; else say so and stop."""
        if not self.active:
            return
        geo = sim.geometry()
        p = self.plan
        braking_m = p.braking_distance_m
        if p.wait_position_m + braking_m > geo.ramp_m:
            raise ConfigError(
                f"waiting position S = {p.wait_position_m:.1f} m plus braking distance {braking_m:.1f} m "
                f"does not fit on the {geo.ramp_m:.0f} m ramp (allowed S <= {geo.ramp_m - braking_m:.1f} m)"
            )
        v_o = geo.main_speed_mps
        decel_m = max(0.0, (v_o**2 - p.v_c**2) / (2 * self.settings.facilitator_decel_mps2))
        self._decel_x_m = self._sc_x_m - decel_m
        if -self._decel_x_m > geo.upstream_m:
            raise ConfigError(
                f"speed-change distance d = {p.d:.0f} m plus the facilitator's braking {decel_m:.0f} m "
                f"does not fit on the {geo.upstream_m:.0f} m upstream mainline"
            )
        if self.d_prime_m > geo.acc_lane_m + geo.downstream_m:
            raise ConfigError(f"EM at d' = {self.d_prime_m:.1f} m lies beyond the end of the corridor")

    # ---- the decision step ---------------------------------------------------------------------
    def step(self, sim: Facade) -> None:
        """One decision: hold, count and appoint every ``queue_period_s``; F and platoon every call."""
        if not self.active:
            return
        now = sim.time_s()
        slow = self._calls % self._slow_every == 0
        self._calls += 1
        if slow:
            self._ramp = sim.vehicles("ramp")
            self._register(sim, self._ramp)
            self._hold_queue_head(sim, self._ramp)
            self._brake_into_queue(sim, self._ramp)
            if not self.cycles or self.cycles[-1].phase != "appointed":
                self._maybe_appoint(sim, now, self._ramp)
        for cycle in self._active:
            self._drive_cycle(sim, now, cycle, self._ramp, slow)
        self._active = [c for c in self._active if c.phase in ("appointed", "released")]

    def _register(self, sim: Facade, ramp: list[str]) -> None:
        """Step 1: a new ramp vehicle registers and may not change lanes until its merge."""
        for veh in ramp:
            if veh not in self._seen_ramp:
                self._seen_ramp.add(veh)
                sim.set_lane_change_mode(veh, LC_MODE_NONE)

    def _queue(self, ramp: list[str]) -> list[str]:
        """Ramp vehicles not in a released platoon, downstream-first."""
        return [v for v in ramp if v not in self._members]

    def _hold_queue_head(self, sim: Facade, ramp: list[str]) -> None:
        """Step 1: the first vehicle of the queue gets the stop at WP; the others queue behind it."""
        queue = self._queue(ramp)
        if queue and queue[0] not in self._held:
            sim.hold(queue[0], self._wait_x_m)
            self._held.add(queue[0])

    def _brake_into_queue(self, sim: Facade, ramp: list[str]) -> None:
        """Step 1 for the vehicles behind the head: brake at b to a stop behind a standing vehicle.

        The speed is held for one queue period T and capped so that the vehicle can still stop
        within the room left, gap - CC0, at the braking rate b: v T + v^2 / (2 b) <= room. Left to
        itself, W99 closes in on a standing queue hard enough to need emergency braking now and then.
        """
        b, period = self.braking_mps2, self.settings.queue_period_s
        for i, veh in enumerate(self._queue(ramp)):
            ahead = sim.leader(veh) if i > 0 else None  # the head brakes for its stop at WP
            if ahead is not None and sim.speed_mps(ahead[0]) < STOPPED_MPS:
                room = max(0.0, ahead[1] - self.cc0_m)
                sim.set_speed(veh, b * (math.sqrt(period**2 + 2.0 * room / b) - period))
                self._approaching.add(veh)
            elif veh in self._approaching:
                sim.set_speed(veh, None)
                self._approaching.discard(veh)

    def waiting(self, sim: Facade, ramp: list[str]) -> list[str]:
        """Step 2: the registered vehicles standing in the queue, downstream-first.

        None while the queue's head has not yet reached its stop at WP (the queue is moving up).
        """
        queue = self._queue(ramp)
        if not queue or not sim.is_stopped(queue[0]):
            return []
        return [v for v in queue if sim.speed_mps(v) < STOPPED_MPS]

    def _maybe_appoint(self, sim: Facade, now: float, ramp: list[str]) -> None:
        """Steps 2-3: with n waiting, appoint F; a refusal passes the request to the next vehicle."""
        waiting = self.waiting(sim, ramp)
        if len(waiting) < self.plan.n:
            return
        declined: list[str] = []
        # Candidates, in the order they will reach SC: mainline vehicles still upstream of the point
        # where F must begin to brake, whose passage of SC keeps constraint b (T_sw since the last).
        for veh in sim.vehicles("main"):
            x = sim.x_m(veh)
            if x >= self._decel_x_m or veh in self._appointed_ever:
                continue
            speed = max(sim.speed_mps(veh), 1.0)
            if now + (self._sc_x_m - x) / speed < self._last_release_s + self.plan.t_sw:
                continue
            self._appointed_ever.add(veh)
            if self._rng.random() < self.settings.acceptance_probability:
                cycle = Cycle(
                    index=len(self.cycles),
                    appointed_s=now,
                    facilitator=veh,
                    declined=declined,
                    waiting_at_appointment=len(waiting),
                )
                self.cycles.append(cycle)
                self._active.append(cycle)
                return
            declined.append(veh)

    def _drive_cycle(self, sim: Facade, now: float, cycle: Cycle, ramp: list[str], slow: bool) -> None:
        """Steps 3-5 for one cycle; vehicles that left the network are noticed on ``slow`` calls."""
        dt = max(sim.step_length_s(), self.decision_period_s)
        p = self.plan
        mainline = set(sim.vehicles("main")) if slow else None
        f = cycle.facilitator
        if not cycle.f_done:
            if mainline is not None and f not in mainline:
                cycle.f_done = True
                if cycle.phase == "appointed":
                    cycle.phase = "aborted"
                    return
            else:
                x_f = sim.x_m(f)
                if cycle.phase == "appointed":
                    if x_f >= self._decel_x_m:
                        # brake on the profile v^2 = v_C^2 + 2 b (x_SC - x), reaching v_C at SC
                        to_sc = max(0.0, self._sc_x_m - x_f - sim.speed_mps(f) * dt)
                        target = math.sqrt(p.v_c**2 + 2 * self.settings.facilitator_decel_mps2 * to_sc)
                        sim.set_speed(f, min(target, max(sim.speed_mps(f), p.v_c)))
                    t_sc = crossing_time(now, dt, cycle.last_f_x_m, x_f, self._sc_x_m)
                    if t_sc is None and x_f >= self._sc_x_m and math.isnan(cycle.last_f_x_m):
                        t_sc = now
                    if t_sc is not None:
                        self._release(sim, now, cycle, t_sc, ramp)
                        sim.set_speed(f, p.v_c)
                        cycle.sc_speed_mps = sim.speed_mps(f)
                        leader = sim.leader(f)
                        cycle.facilitator_leader = leader[0] if leader else None
                t_mp = crossing_time(now, dt, cycle.last_f_x_m, x_f, 0.0)
                if t_mp is not None:
                    cycle.f_mp_time_s = t_mp
                if cycle.phase == "released" and x_f >= self.d_prime_m:
                    sim.set_speed(f, None)
                    cycle.f_done = True
                cycle.last_f_x_m = x_f
        lead = cycle.facilitator_leader
        if lead is not None and not cycle.leader_past_mp:
            if mainline is not None and lead not in mainline:
                cycle.leader_past_mp = True
            else:
                x_l = sim.x_m(lead)
                t_l = crossing_time(now, dt, cycle.last_leader_x_m, x_l, 0.0)
                if t_l is not None:
                    cycle.leader_mp_time_s = t_l
                cycle.leader_past_mp = x_l > 0
                cycle.last_leader_x_m = x_l
        if cycle.phase == "released":
            self._steer_platoon(sim, now, dt, cycle, ramp if slow else None)
            if cycle.f_done and all(m.done for m in cycle.members):
                cycle.phase = "finished"

    def _release(self, sim: Facade, now: float, cycle: Cycle, t_sc: float, ramp: list[str]) -> None:
        """Step 4: schedule the first n waiting vehicles so member j reaches MP at T_F - (n - j) h_C."""
        p = self.plan
        cycle.sc_time_s = t_sc
        cycle.f_mp_planned_s = t_sc + p.d / p.v_c
        cycle.phase = "released"
        self._last_release_s = t_sc
        waiting = self.waiting(sim, ramp)[: p.n]
        for j, veh in enumerate(waiting):
            x0 = sim.x_m(veh)
            distance = max(-x0, 1.0)
            duration = 2 * distance / p.v_c  # constant acceleration from standstill to v_C at MP
            # Member j reaches MP (n - j) h_C before F. The leader's start is F's passage of SC, up to
            # one step in the past: the tracking below makes up for that fraction of a step.
            target = cycle.f_mp_planned_s - (p.n - j) * p.h_c
            member = Member(
                veh=veh,
                index=j,
                x0_m=x0,
                start_s=target - duration,
                accel_mps2=p.v_c**2 / (2 * distance),
                mp_target_s=target,
                last_x_m=x0,
            )
            cycle.members.append(member)
            self._members[veh] = member
            sim.set_speed_mode(veh, SPEED_MODE_TRAJECTORY)
            sim.set_speed(veh, 0.0)
            self._approaching.discard(veh)
            if veh in self._held:
                sim.release(veh)
                self._held.discard(veh)

    def _steer_platoon(
        self, sim: Facade, now: float, dt: float, cycle: Cycle, ramp: list[str] | None
    ) -> None:
        """Step 5: track each member's trajectory, merge it on the acceleration lane, hand it back at EM.

        ``ramp`` (given on the slow calls) tells which members are still in the network.
        """
        p = self.plan
        present = set(ramp) if ramp is not None else None
        geo = sim.geometry()
        ahead: tuple[float, float] | None = None  # (x, speed) of the member ahead on the ramp lane
        for m in cycle.members:
            if m.done:
                continue
            if present is not None and m.veh not in present:
                m.done = True
                continue
            x = sim.x_m(m.veh)
            speed = sim.speed_mps(m.veh)
            t_mp = crossing_time(now, dt, m.last_x_m, x, 0.0)
            if t_mp is not None:
                m.mp_time_s = t_mp
                m.mp_speed_mps = speed
            m.last_x_m = x
            if m.failed:
                if x >= self.d_prime_m:
                    m.done = True
                continue
            if x >= self.d_prime_m:
                sim.set_speed(m.veh, None)
                m.done = True
                continue
            if now + dt > m.start_s:
                # Dead-beat tracking of the planned trajectory, capped by the gap guard against the
                # vehicle ahead on the ramp lane: the member ahead, or for the first one, the leader.
                command = max(0.0, (m.x_nominal(now + dt, p.v_c) - x) / dt)
                if ahead is None and m.index == 0:
                    found = sim.leader(m.veh)
                    if found is not None:
                        ahead = (x + found[1] + self.vehicle_length_m, sim.speed_mps(found[0]))
                if ahead is not None:
                    gap = ahead[0] - self.vehicle_length_m - x
                    command = min(command, max(0.0, ahead[1] + (gap - GUARD_GAP_M) / GUARD_TIME_S))
                sim.set_speed(m.veh, command)
            if math.isnan(m.merge_x_m):
                ahead = (x, speed)
            if sim.on_acceleration_lane(m.veh):
                if not m.merge_requested and self._merge_gap_ok(sim, cycle, m, x):
                    sim.set_lane_change_mode(m.veh, LC_MODE_MERGE)
                    sim.change_lane(m.veh, 1, MERGE_REQUEST_S)
                    m.merge_requested = True
                elif x > geo.acc_lane_m - MERGE_GIVE_UP_BEFORE_END_M:
                    self._fail(sim, m)
            elif m.merge_requested and math.isnan(m.merge_x_m):
                m.merge_x_m = x
                sim.set_lane_change_mode(m.veh, LC_MODE_DEFAULT)
                sim.set_speed_mode(m.veh, SPEED_MODE_DEFAULT)

    def _merge_gap_ok(self, sim: Facade, cycle: Cycle, m: Member, x: float) -> bool:
        """True once F, the next vehicle behind the member on the through lane, is far enough back.

        Far enough: a net gap of at least CC0 + CC1 * v_F / 2, half the W99 following distance.
        """
        f = cycle.facilitator
        if cycle.f_done:
            return True
        x_f = sim.x_m(f)
        if x_f > x:
            return False
        net_gap = x - self.vehicle_length_m - x_f
        return net_gap >= self.cc0_m + 0.5 * self.cc1_s * sim.speed_mps(f)

    def _fail(self, sim: Facade, m: Member) -> None:
        """A member that could not merge is handed back to SUMO's own merging."""
        m.failed = True
        sim.set_lane_change_mode(m.veh, LC_MODE_DEFAULT)
        sim.set_speed_mode(m.veh, SPEED_MODE_DEFAULT)
        sim.set_speed(m.veh, None)

    # ---- results -----------------------------------------------------------------------------
    def tables(self) -> dict[str, pd.DataFrame]:
        """The ``cycles`` table: plan against execution for every merging cycle."""
        p = self.plan
        rows = []
        for c in self.cycles:
            members = c.members
            mp_times = [m.mp_time_s for m in members]
            headways = np.diff(mp_times) if len(mp_times) > 1 else np.array([])
            leader = members[0] if members else None
            rows.append(
                {
                    "cycle": c.index,
                    "phase": c.phase,
                    "planned_n": p.n,
                    "planned_v_c_kmh": p.v_c * 3.6,
                    "planned_d_m": p.d,
                    "platoon_size": len(members),
                    "waiting_at_appointment": c.waiting_at_appointment,
                    "appointed_s": c.appointed_s,
                    "facilitator": c.facilitator,
                    "declined": ",".join(c.declined),
                    "release_s": c.sc_time_s,
                    "facilitator_speed_at_sc_kmh": c.sc_speed_mps * 3.6,
                    "facilitator_mp_planned_s": c.f_mp_planned_s,
                    "facilitator_mp_s": c.f_mp_time_s,
                    "leader_mp_planned_s": leader.mp_target_s if leader else math.nan,
                    "leader_mp_s": leader.mp_time_s if leader else math.nan,
                    "leader_arrival_error_s": (leader.mp_time_s - leader.mp_target_s) if leader else math.nan,
                    "leader_speed_at_mp_kmh": leader.mp_speed_mps * 3.6 if leader else math.nan,
                    "mean_member_speed_at_mp_kmh": mean_or_nan([m.mp_speed_mps for m in members]) * 3.6,
                    "planned_h_c_s": p.h_c,
                    "headways_at_mp_s": ",".join(f"{h:.3f}" for h in headways),
                    "mean_headway_at_mp_s": float(np.mean(headways)) if len(headways) else math.nan,
                    "max_headway_error_s": (
                        float(np.max(np.abs(headways - p.h_c))) if len(headways) else math.nan
                    ),
                    "gap_at_mp_s": c.f_mp_time_s - c.leader_mp_time_s,
                    "g_create_s": p.g_create,
                    "merge_positions_m": ",".join(f"{m.merge_x_m:.1f}" for m in members),
                    "merge_failures": sum(m.failed for m in members),
                    "failed_members": ",".join(m.veh for m in members if m.failed),
                }
            )
        return {"cycles": pd.DataFrame(rows)}

    def summary(self) -> dict[str, object]:
        """CoMC figures for ``summary.json``."""
        out: dict[str, object] = {
            "controller": "comc",
            "comc_active": self.active,
            "comc_inactive_reason": self.inactive_reason,
            "plan": self.plan.as_json(),
        }
        released = [c for c in self.cycles if c.members]
        leaders = [c.members[0] for c in released if not math.isnan(c.members[0].mp_time_s)]
        sizes = [len(c.members) for c in released]
        out.update(
            cycles=len(released),
            cycles_aborted=sum(c.phase == "aborted" for c in self.cycles),
            requests_declined=sum(len(c.declined) for c in self.cycles),
            mean_platoon_size=float(np.mean(sizes)) if sizes else math.nan,
            arrival_error_s=float(np.mean([abs(m.mp_time_s - m.mp_target_s) for m in leaders]))
            if leaders
            else math.nan,
            merge_failures=sum(m.failed for c in released for m in c.members),
        )
        return out
