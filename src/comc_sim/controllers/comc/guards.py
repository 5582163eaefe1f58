"""The gap rules that keep held vehicles safe: the ramp gap guard, the chain guard, the merge gaps.

Pure functions of speeds, gaps and the planner's parameters; :mod:`.platoon` and :mod:`.merge`
apply them to what the facade reads.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from comc_sim.controllers.comc.state import Ahead
from comc_sim.planner.inputs import PlannerParams

GUARD_GAP_S = 0.5
"""Gap guard: a member whose net gap to the vehicle ahead falls below CC0 + 0.5 s * v is handed
back to SUMO's safe car-following at once (counted as ``guard_interventions``)."""

CHAIN_DECEL_MPS2 = 1.0
"""Chain guard: a chain vehicle (member past MP, F past SC) closing in on a slower vehicle ahead is
handed back to W99 while the gap still exceeds CC0 + CC1 v by what it needs to shed the closing
speed at this rate plus one second of it (m/s^2)."""

LEADER_BRAKING_MPS2 = 1.0
"""A member does not change lanes behind a through-lane vehicle braking harder than this (m/s^2):
the gap rules assume a leader holding its speed. Behind a human-driven jam wave braking at 3-4
m/s^2, CAV members (decel b = 2.75 m/s^2) that changed into the gap with the static gap rules were
rear-ended by the members following them (2B, 80 % CAVs, seed 1, t = 381-390 s: 4 collisions)."""

CHAIN_CLOSING_MPS = 0.1
"""Closing speeds below this count as following at the same speed (m/s)."""

CHAIN_CLEAR_M = 150.0
"""A chain vehicle with no slower vehicle within this distance ahead is checked twice a second
only (m): in 0.5 s even an emergency stop ahead (9 m/s^2) closes the gap by under 20 m, and the
chain guard then hands it back with more than 100 m left, where W99 needs under 3 m/s^2."""


def ramp_gap_ok(gap_m: float, speed_mps: float, params: PlannerParams) -> bool:
    """Whether a member on the ramp keeps at least CC0 + ``GUARD_GAP_S`` v to the member ahead."""
    return gap_m >= params.cc0 + GUARD_GAP_S * speed_mps


def chain_gap_ok(speed_mps: float, leader_mps: float, gap_m: float, params: PlannerParams) -> bool:
    """Whether a vehicle holding ``speed_mps`` may go on holding it behind a leader.

    No if the net gap is under CC0 + CC1 v / 2, or if it closes in on a slower leader and the gap
    left above CC0 + CC1 v is less than the closing speed shed at ``CHAIN_DECEL_MPS2`` plus one
    second of it.
    """
    if gap_m < params.cc0 + 0.5 * params.cc1 * speed_mps:
        return False
    closing = speed_mps - leader_mps
    if closing <= CHAIN_CLOSING_MPS:
        return True
    return gap_m >= params.cc0 + params.cc1 * speed_mps + closing**2 / (2 * CHAIN_DECEL_MPS2) + closing


def shed_speed_mps(leader_mps: float, gap_m: float, held_mps: float, params: PlannerParams) -> float:
    """The highest speed a member on the ramp may keep behind a vehicle not held on its plan (m/s).

    The leader's speed plus the closing speed that can be shed at ``CHAIN_DECEL_MPS2`` over the gap
    left above the following distance CC0 + CC1 v at the held speed ``held_mps`` (v_C: the chain's
    spacing); within it, the leader's speed. This is the chain guard's rule (:func:`chain_gap_ok`)
    where the safe speed cannot be given back: on the ramp SUMO's safe speed would also brake the
    member to the ramp's limit. Past MP, W99 takes over with the closing speed shed. Without it a
    member kept v_C on the ramp at h_C, right at W99's threshold CC0 + CC1 v, behind a member that
    had missed the gap and was braking under W99: handed to W99 at MP with 20.7 m gap and 2.05 m/s
    closing speed, W99 braked with its leader inside the threshold until the threshold, shrinking
    with its speed, fell below the gap with 1.75 m/s still to shed, and W99's "decrease distance"
    branch then asked for 10.4 m/s^2 (2C, seed 4, ramp.781, t = 5603 s: the one emergency brake of
    the 60 CoMC runs of the paper experiment). The distance counts at v_C, not at the member's own
    speed, for that reason: measured at its own speed, the threshold a member shrank by braking
    made room for a closing speed again, and a member slowing with its leader at 1.4 m/s^2 reached
    MP 1.24 m/s faster than it (same run, t = 5601.3 s).
    """
    room_m = gap_m - params.cc0 - params.cc1 * held_mps
    return leader_mps + math.sqrt(2 * CHAIN_DECEL_MPS2 * max(0.0, room_m))


def classify_ahead(gap_m: float, speed_mps: float, leader_mps: float) -> Ahead:
    """CLEAR when the leader is ``CHAIN_CLEAR_M`` or more ahead and not slower; else WATCH."""
    clear = gap_m >= CHAIN_CLEAR_M and leader_mps >= speed_mps - CHAIN_CLOSING_MPS
    return Ahead.CLEAR if clear else Ahead.WATCH


def may_wait(ahead: Ahead, pred_held: bool) -> bool:
    """Whether a chain vehicle may wait for the next slow call to be checked again.

    Yes with nothing slower near ahead, or behind a chain vehicle that is still held at v_C.
    """
    return ahead is Ahead.CLEAR or (ahead is Ahead.CHAIN and pred_held)


def merge_gap_m(
    follower_mps: float, leader_mps: float, late: bool, params: PlannerParams, leader_free: bool = True
) -> float:
    """Net gap a lane change needs between a follower and its new leader (m).

    Half the W99 following distance, CC0 + CC1 v / 2, plus the distance to shed any closing speed at
    the braking rate b. A member merging late, in W99's safe mode and often into a stream slower
    than itself, needs the whole following distance CC0 + CC1 v: with half of it, W99 braked one at
    9 m/s^2 just after its change (2A, extra_members = 0, seed 2). Its closing speed counts at 2 b,
    as the follower brakes while the member accelerates (at up to a_max = b): shed at b, a member
    starting from the lane's end needed about 230 m behind it and waited up to 17 min for them (2C,
    seed 10); with 2 b, about 130 m and 3.6 min. Only if the member is free to accelerate
    (``leader_free``): behind a through-lane vehicle slower than the follower it is not, and the
    follower sheds the closing speed alone, at b (near capacity a late merger changed behind another
    one crawling away from the lane's end and was rear-ended by the next platoon at 26 m/s,
    2200 + 300 veh/h, seed 302, t = 1644 s).
    """
    closing = max(0.0, follower_mps - leader_mps)
    time_gap_s = params.cc1 if late else 0.5 * params.cc1
    shed = 2 * params.b if late and leader_free else params.b
    return params.cc0 + time_gap_s * follower_mps + closing**2 / (2 * shed)


COLUMN_MAX = 30
"""At most this many through-lane vehicles ahead of a late merger are read for
:func:`column_travel_m` (a standing column near the lane's end holds fewer)."""


def column_travel_m(column: Iterable[tuple[float, float]], params: PlannerParams) -> float:
    """How far a vehicle can still travel if every vehicle ahead of it brakes to a stop at b (m).

    ``column``: (net gap m, speed m/s) of the vehicles ahead in its lane, nearest first, each gap
    to the vehicle before it. Each stops at b, CC0 behind the one ahead (harder if that one makes
    it): behind the k-th the vehicle has sum_i<=k (gap_i - CC0) + v_k^2 / 2b (the lengths cancel).
    The minimum over k; read only as far as the sum of gaps can still lower it (gaps under CC0, of
    vehicles creeping at a standstill, aside), so a standing column counts to its front and a
    flowing lane to its first vehicles. Infinite with none ahead.
    """
    best = math.inf
    room_m = 0.0
    for gap_m, speed_mps in column:
        room_m += gap_m - params.cc0
        if room_m >= best:
            break
        best = min(best, max(0.0, room_m + speed_mps**2 / (2 * params.b)))
    return best


def stop_behind_gap_m(follower_mps: float, travel_m: float, params: PlannerParams) -> float:
    """Net gap a follower needs to stop behind a vehicle that travels ``travel_m`` before it stands (m).

    The follower brakes at b after the following distance CC0 + CC1 v; ``travel_m`` is from
    :func:`column_travel_m`. Applied to a late merger on top of :func:`merge_gap_m`, which covers a
    member that keeps its speed.

    A late merger rolling up behind a standing column is such a vehicle: the gap rule of
    :func:`merge_gap_m` holds the member at its speed and counts only the closing speed to it, the
    column then stops it short. Adaptive peak, fixed plan, seed 8, t = 4613.1-4620.8 s: ramp.424-427
    of F's own cycle stood at the lane's end; 429-433, rolling up behind them at 4.6-14.2 m/s,
    changed one per step in front of F (main.2086), each behind the one just changed and braking
    behind it at up to 3.7 m/s^2 (433: 38 m in front of F at 21.9 m/s against 32 m needed); F,
    braked by W99 at 1.7-2.75 m/s^2, closed in on ramp.433 at 6.5 m/s from 16 m and hit it at 4.7
    against 3.1 m/s. With the column counted 433 could travel 49.2 m and needed 59.4 m; the first
    refused is 431 (82.7 m in front of F, 86.4 m needed), after 430 (103.6 m, 99.7 m needed).
    """
    return params.cc0 + params.cc1 * follower_mps + follower_mps**2 / (2 * params.b) - travel_m


def merge_gap_ahead_m(member_mps: float, leader_mps: float, late: bool, params: PlannerParams) -> float:
    """Net gap a merging member needs to its new leader on the through lane (m).

    As :func:`merge_gap_m`, but the member sheds any closing speed alone, at b: its new leader does
    not accelerate for it, and in a jam it brakes. With the 2 b of the gap behind, late-merging CAVs
    changed into a through lane braking into a human-driven jam at 24 m/s against 12 m/s and were
    rear-ended by the members behind them (2B, 80 % CAVs, seed 1, t = 381-390 s: 4 collisions).
    """
    closing = max(0.0, member_mps - leader_mps)
    time_gap_s = params.cc1 if late else 0.5 * params.cc1
    return params.cc0 + time_gap_s * member_mps + closing**2 / (2 * params.b)
