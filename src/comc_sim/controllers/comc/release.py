"""Step 4, the release: which members fit, their planned trajectories and launch rates, the jam check.

Pure functions of positions, speeds and the plan (no facade), tested like the planner.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from comc_sim.controllers.comc.state import Member
from comc_sim.planner.inputs import PlannerParams
from comc_sim.planner.model import Plan

JAM_FRACTION = 0.5
"""At F's passage of SC the merge area counts as jammed where a through-lane vehicle is slower than
this fraction of v_C (a stricter test, like "any vehicle 3 m/s slower than v_C", called off one
cycle in four in 2B and 2C, mostly for the dip behind the previous cycle)."""

JAM_AREA_M = (-50.0, 440.0)
"""Where the jam test looks: from just before MP to 200 m past the acceleration lane, about as far
as a stop-and-go wave travels upstream (about 5 m/s) while the platoon drives to MP (m from MP)."""


def merge_area_jammed(through_lane: Iterable[tuple[float, float]], v_c_mps: float) -> bool:
    """Whether any through-lane vehicle in ``JAM_AREA_M``, as (x m, speed m/s), is below ``JAM_FRACTION`` v_C.

    A platoon released then meets the congestion at MP at v_C: in 2C (seed 8) one did, braked hard
    on the acceleration lane, and W99 (members handed back one by one) rear-ended ten.
    """
    slow = JAM_FRACTION * v_c_mps
    return any(JAM_AREA_M[0] <= x <= JAM_AREA_M[1] and v < slow for x, v in through_lane)


REACH_ACCEL_FRACTION = 0.8
"""A held formed queue counts as waiting when its head can reach MP in time accelerating at this
fraction of a_max (the rest is margin for the followers' delayed profiles, checked at release)."""


def reach_m(plan: Plan, params: PlannerParams) -> float:
    """Farthest distance before MP from which a platoon leader of n still reaches MP as planned (m).

    Released at F's passage of SC, the leader has t_ACC = d / v_C - n h_C (eq. 15) to reach MP at
    v_C: accelerating at a (``REACH_ACCEL_FRACTION`` a_max) and then holding v_C it covers
    v_C t_ACC - v_C^2 / 2a; at least S (eq. 17), where eq. (16) starts it.
    """
    accel = REACH_ACCEL_FRACTION * params.a_max
    return max(plan.wait_position_m, plan.v_c_mps * plan.t_acc_s - plan.v_c_mps**2 / (2 * accel))


def platoon_size(
    plan: Plan,
    extra_members: int,
    waiting: int,
    predicted_gap_s: float | None,
    leader_speed_mps: float,
) -> int:
    """How many of the ``waiting`` fit into the gap F's leader will actually leave at MP.

    The plan assumes F's leader keeps v_O (eq. 23); if it is slower (a disturbance left over from
    earlier), the gap at MP is T_F - T_leader, predicted from the leader's present speed
    (``predicted_gap_s``; None without a leader), and only as many members as the gap constraint a
    allows are released; none if the leader is slower than v_C (it would close the gap). A gap with
    room for more than n takes up to ``extra_members`` more of the waiting. Only vehicles standing
    at their stops are released: an anticipated F may find fewer than n (``waiting``) at SC.
    """
    most = min(plan.n + extra_members, waiting)
    if predicted_gap_s is None or not math.isfinite(predicted_gap_s):
        fits = most
    elif leader_speed_mps < plan.v_c_mps:
        return 0
    else:
        spare = plan.g_require_s - plan.n * plan.h_c_s  # h_O (tabulated) or h_C (printed), beyond n h_C
        fits = math.floor((predicted_gap_s - spare) / plan.h_c_s + 1e-9)
    return max(0, min(most, fits))


def plan_members(
    vehicles: list[str], xs_m: list[float], f_mp_s: float, now_s: float, dt_s: float, plan: Plan
) -> list[Member]:
    """Planned trajectories of the first queued vehicles: member j at MP at T_F - (size - j) h_C.

    ``xs_m`` are where they stand. Each starts from there with the constant acceleration that
    reaches v_C at MP (eq. 16 for the leader), at the time that profile needs. In a platoon of more
    than n that start would lie before the release: the leader then starts at once, accelerates
    harder and holds v_C from the moment it reaches it, and every follower drives the leader's
    profile delayed so that it passes MP h_C after the one ahead (it keeps at least its standing gap
    plus about 0.8 s of its speed to the one ahead). ``f_mp_s`` is F's planned passage of MP, T_F =
    t_SC + d / v_C (eq. 15).
    """
    v_c, h_c = plan.v_c_mps, plan.h_c_s
    size = len(vehicles)
    targets = [f_mp_s - (size - j) * h_c for j in range(size)]
    lead_m = max(-xs_m[0], 1.0)
    # eq. (16) for everybody; the leader's start is F's passage of SC, up to a step in the past
    if targets[0] - 2 * lead_m / v_c >= now_s - dt_s:
        members = []
        for j, (veh, x0, target) in enumerate(zip(vehicles, xs_m, targets, strict=True)):
            distance = max(-x0, 1.0)
            start, accel = target - 2 * distance / v_c, v_c**2 / (2 * distance)
            members.append(Member(veh, j, x0, start, accel, target, x_est_m=x0, last_x_m=x0))
        return members
    room = v_c * (targets[0] - now_s) - lead_m  # distance "lost" to the acceleration phase
    accel = v_c**2 / (2 * room) if room > 0 else math.inf
    members = []
    for j, (veh, x0, target) in enumerate(zip(vehicles, xs_m, targets, strict=True)):
        delay = j * h_c - (xs_m[0] - x0) / v_c
        start = now_s + delay
        members.append(
            Member(veh, j, x0, start, accel, target, cruise_s=start + v_c / accel, x_est_m=x0, last_x_m=x0)
        )
    return members


def planned_x_m(member: Member, t_s: np.ndarray, v_c_mps: float) -> np.ndarray:
    """Planned front-bumper positions at times ``t_s``: standing, accelerating, then at v_C."""
    cruise_s = member.mp_target_s if math.isnan(member.cruise_s) else member.cruise_s
    moving = np.clip(t_s, member.start_s, cruise_s) - member.start_s
    x_m: np.ndarray = np.where(
        t_s <= cruise_s,
        member.x0_m + 0.5 * member.accel_mps2 * moving**2,
        (t_s - member.mp_target_s) * v_c_mps,
    )
    return x_m


def min_planned_gap_m(members: list[Member], v_c_mps: float, length_m: float, dt_s: float) -> float:
    """Smallest net gap between consecutive members along their planned trajectories (m)."""
    if len(members) < 2:
        return math.inf
    t = np.arange(min(m.start_s for m in members), members[-1].mp_target_s + 1.0, dt_s)
    xs = np.stack([planned_x_m(m, t, v_c_mps) for m in members])
    return float(np.min(xs[:-1] - xs[1:]) - length_m)


START_TOLERANCE_S = 0.15
"""A member may be planned to start this much before the release (s): F's passage of SC is
interpolated within the step, so the leader's eq. (16) start lies up to one step in the past."""

FEASIBILITY_DT_S = 0.1
"""Time grid on which a larger platoon's planned gaps are checked at its release (s)."""


def feasible(
    members: list[Member], plan: Plan, params: PlannerParams, release_s: float = -math.inf
) -> bool:
    """Within a_max, nobody planned to start before the release, members never closer than CC0.

    Consecutive members are checked along their plans. A follower standing far behind the one
    ahead (a formed queue held where it stood) would have to start before the release to keep its
    place in the platoon (:func:`plan_members`); planned that way it lagged its plan, was handed to
    W99 on the ramp and collided (2B, strict, seed 2).
    """
    if any(m.accel_mps2 > params.a_max for m in members):
        return False
    if any(m.start_s < release_s - START_TOLERANCE_S for m in members):
        return False
    return min_planned_gap_m(members, plan.v_c_mps, params.length, FEASIBILITY_DT_S) >= params.cc0


def launch(member: Member, now_s: float, dt_s: float, v_c_mps: float) -> tuple[float, float]:
    """(acceleration m/s^2, its duration s) that brings ``member`` to MP at its planned time.

    SUMO moves a vehicle by v(t + dt) dt each step, so after N steps at acceleration a it has
    covered a dt^2 N (N + 1) / 2: the rate is chosen to cover the distance to MP exactly in the
    N = (T_j - now) / dt steps left (it differs from v_C^2 / 2D by well under 1 %). A member of a
    platoon of more than n (``cruise_s`` set) accelerates for K steps to v_C and holds it for the
    N - K left, K chosen (rounded up) so that the two cover the distance to MP.
    """
    steps = max((member.mp_target_s - now_s) / dt_s, 1.0)
    distance = -member.x0_m
    if math.isnan(member.cruise_s):
        accel = 2 * distance / (dt_s * dt_s * steps * (steps + 1))
        whole = math.ceil(steps - 1e-9)
    else:
        # K steps at a to v_C = K a dt cover v_C dt (K + 1) / 2, the N - K steps at v_C the rest.
        whole = max(1, math.ceil(2 * steps + 1 - 2 * distance / (v_c_mps * dt_s) - 1e-9))
        accel = v_c_mps / (whole * dt_s)
    return accel, whole * dt_s
