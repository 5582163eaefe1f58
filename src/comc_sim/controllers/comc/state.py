"""The controller's state: platoon members, merging cycles, their phases, and the counters it reports."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum


class MemberPhase(Enum):
    """Where a platoon member is in its cycle (the values are the ``cycles`` table's words)."""

    WAITING = "waiting"
    """Standing in the queue, planned, not yet started."""
    ACCELERATING = "accelerating"
    """On its commanded constant acceleration towards MP."""
    CRUISING = "cruising"
    """Holding v_C (from MP, or sooner in a platoon of more than n), not yet merged."""
    SHEDDING = "shedding"
    """On the ramp, off its plan behind a vehicle that is not held on its own: slowed by command to
    the speed it can shed onto that vehicle (:func:`.guards.shed_speed_mps`); cruising, with the
    safe speed back, from MP."""
    MERGED = "merged"
    """In the through lane, holding v_C to EM."""
    LATE_MERGE = "late_merge"
    """Missed the created gap: waits at a stop near the lane's end for a free gap of its own."""
    DONE = "done"
    """Handed back to the car-following model (or lost to a teleport); not looked at any more."""


MOVING = (MemberPhase.ACCELERATING, MemberPhase.CRUISING, MemberPhase.SHEDDING)
"""The phases of a member driving to MP and on the acceleration lane, not yet merged."""

ON_PLAN = (MemberPhase.ACCELERATING, MemberPhase.CRUISING)
"""The phases of a member driving its planned trajectory (held on it unless it has the safe speed)."""


class CyclePhase(Enum):
    """Where a merging cycle is (the values are the ``cycles`` table's ``phase`` column)."""

    APPOINTED = "appointed"
    """F appointed, not yet braking."""
    BRAKING = "braking"
    """F brakes to reach v_C at SC."""
    RELEASED = "released"
    """F passed SC; the platoon drives its planned trajectories and merges."""
    FINISHED = "finished"
    """F and every member are handed back."""
    ABORTED = "aborted"
    """Called off at SC (no room ahead of F, or the merge area jammed): nobody was released."""


OPEN_PHASES = (CyclePhase.APPOINTED, CyclePhase.BRAKING, CyclePhase.RELEASED)
"""Phases of a cycle still being driven."""

BEFORE_SC = (CyclePhase.APPOINTED, CyclePhase.BRAKING)
"""Phases of a cycle whose F has not reached SC yet."""


class FacilitatorState(Enum):
    """How F is driven."""

    APPROACHING = "approaching"
    """On its way to SC (driving freely, then braking to v_C)."""
    CHAINED = "chained"
    """Holds v_C exactly without the car-following safe speed, as the platoon does (SC to EM)."""
    SAFE = "safe"
    """Holds v_C as a cap on W99's speed after a chain-guard intervention: the safe speed back on
    and no deceleration limit (speed mode 27, ``Facade.cap_speed``), so that W99 may brake as hard
    as its leader makes it, as it would without a command."""
    DONE = "done"
    """Handed back at EM, or when the cycle was called off."""


class Ahead(Enum):
    """What a chain check found ahead of a chain vehicle (:func:`guards.classify_ahead`)."""

    CHAIN = "chain"
    """The held chain vehicle just ahead, at the same speed."""
    CLEAR = "clear"
    """Nothing ahead, or nothing slower within ``guards.CHAIN_CLEAR_M``."""
    WATCH = "watch"
    """Anything else: check every step."""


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
    phase: MemberPhase = MemberPhase.WAITING
    mp_time_s: float = math.nan
    mp_speed_mps: float = math.nan
    merge_x_m: float = math.nan
    merge_s: float = math.nan
    """When the change to the through lane was seen (a simulation step)."""
    accel_end_s: float = math.nan
    """End of the commanded acceleration (a simulation step at or just after MP)."""
    self_driving: bool = False
    """Human-driven, or behind a human-driven member: let go at its start, it drives itself."""
    missed_gap: bool = False
    """Did not merge into the created gap (merged late, or was lost to a teleport)."""
    guarded: bool = False
    """A guard handed this member to SUMO's safe car-following while it was held."""
    safe_speed: bool = False
    """SUMO's safe speed is on again (at EM, on a missed gap, or from a guard intervention)."""
    ahead: Ahead = Ahead.WATCH
    """What the last chain check found ahead."""
    merge_lane_changes_set: bool = False
    """The member's lane changes are the commanded ones (set once, on the acceleration lane)."""
    merge_requested: bool = False
    """A change to the through lane has been requested (so leaving the lane means it happened)."""
    stop_dropped: bool = False
    """A late-merging member's stop at the lane's end was dropped for this step's change request."""
    x_est_m: float = math.nan
    """Last position read (m from MP)."""
    last_x_m: float = math.nan
    """Position at the previous read, for interpolating the passage of MP."""


@dataclass
class Cycle:
    """One coordinative merging cycle: a gap creation and a platoon merge."""

    index: int
    appointed_s: float
    facilitator: str
    declined: list[str]
    waiting_at_appointment: int
    phase: CyclePhase = CyclePhase.APPOINTED
    anticipated: bool = False
    """Appointed from predictions (:mod:`.anticipation`), not after n stood."""
    late_merge_gap: bool = False
    """F made its gap for members of an earlier cycle still waiting to merge late; nobody was released
    (``[comc] late_merge_gap``)."""
    predicted_formed_s: float = math.nan
    """When the first n were predicted to stand, at the appointment."""
    predicted_sc_s: float = math.nan
    """F's passage of SC, predicted at the appointment."""
    expected_size: int = 0
    """Members predicted to stand by then (anticipated appointments)."""
    standing_at_sc: int = 0
    """Vehicles standing at their stops when F passed SC."""
    facilitator_state: FacilitatorState = FacilitatorState.APPROACHING
    facilitator_leader: str | None = None
    sc_time_s: float = math.nan
    sc_speed_mps: float = math.nan
    f_mp_planned_s: float = math.nan
    f_mp_time_s: float = math.nan
    f_em_s: float = math.nan
    leader_mp_time_s: float = math.nan
    leader_mp_expected_s: float = math.nan
    """F's leader's passage of MP, predicted at SC from its speed then."""
    predicted_gap_s: float = math.nan
    """Gap at MP between F's leader and F, predicted at release from the leader's speed (s)."""
    leader_speed_mps: float = math.nan
    """Speed of F's leader when F passed SC."""
    f_ahead: Ahead = Ahead.WATCH
    members: list[Member] = field(default_factory=list)
    live_from: int = 0
    """Members before this index are done (not looked at any more)."""
    last_f_x_m: float = math.nan
    last_leader_x_m: float = math.nan


@dataclass
class Counters:
    """Interventions the controller reports in ``summary.json``."""

    guard_interventions: int = 0
    """Members handed back to safe car-following on the ramp by the gap guard."""
    chain_interventions: int = 0
    """Chain vehicles (members past MP, F from SC) handed back by the chain guard."""
    holds_refused: int = 0
    """Stops SUMO refused (too close to brake for); retried by the queue."""
    humans_released: int = 0
    """Human-driven ramp vehicles let go from WP one by one (mixed traffic)."""
    anticipation_fallbacks: int = 0
    """Appointments by the count rule, once n stood, because the platoon's completion could not be
    predicted before it happened (a stop refused, a move up not yet predictable)."""
    anticipation_short: int = 0
    """Anticipated cycles in which fewer than n stood at F's passage of SC (fewer released, or called off)."""
    queue_overflow: int = 0
    """Ramp vehicles whose first stop (their place, or behind the vehicle ahead if that stands further
    back) lay behind the ramp's entry: not held at first, they followed the queue by car-following
    until their stop was on the ramp (:meth:`.queue.RampQueue.tidy`)."""
    vehicles_lost: int = 0
    """Vehicles under control (queued, released members, F) that left before the controller let go:
    SUMO teleported them (stuck too long) or they arrived; they are dropped, not commanded again."""
    late_merge_call_offs: int = 0
    """Cycles called off at F's passage of SC because members of an earlier one still waited on the
    acceleration lane to merge late, the merge area being clear otherwise (also counted in
    ``cycles_aborted``)."""
    late_merge_gaps: int = 0
    """Cycles in which, for the same reason, F made its gap for the late mergers instead
    (``[comc] late_merge_gap``): counted here and in ``late_merge_call_offs``, not aborted."""


def crossing_time(t_s: float, dt_s: float, x_prev: float, x_now: float, at: float) -> float | None:
    """Time at which a position moving from ``x_prev`` (at t - dt) to ``x_now`` (at t) passed ``at``."""
    if math.isnan(x_prev) or not (x_prev < at <= x_now):
        return None
    return t_s - dt_s + dt_s * (at - x_prev) / (x_now - x_prev)
