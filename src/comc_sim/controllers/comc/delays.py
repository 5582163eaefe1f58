"""Where ramp vehicles lose time: each ramp vehicle's delay split into the parts of its trip.

The controller records timestamps it sees anyway (registration, standing at its stop, its platoon
formed, F at SC, MP, the lane change) plus the crossings of the measured section's two ends, read
twice a second and interpolated. Each part is the time between two of them minus the ideal time
(at the design speeds) over the distance covered meanwhile, so the parts add up to the measured
delay, travel time minus ideal time over the section (:mod:`comc_sim.sim.metrics`):

- ``approach``: section entry to standing at its first queue stop (driving and braking there);
- ``formation``: standing to the moment its platoon has formed (n standing, the vehicle among them);
- ``wait_f``: formed to F's passage of SC (the release); the moving up of the queue is credited here;
- ``release``: release to MP (its own start, h_C after the one ahead, and the acceleration);
- ``merge``: MP to the change into the through lane (a late merge waits here);
- ``downstream``: the change to the section's exit (v_C to EM, then re-acceleration).

The model's own parts (eqs. 12-20) are :func:`model_parts`; their sum is the planner's ramp delay.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from comc_sim.planner.inputs import PlannerParams
from comc_sim.planner.model import Plan

PARTS = ("approach", "formation", "wait_f", "release", "merge", "downstream")
"""The parts of a ramp vehicle's delay, in trip order (the ``ramp_delays`` table's ``*_delay_s`` columns)."""

PART_TITLES = {
    "approach": "approach and braking to its queue place",
    "formation": "waiting for the platoon to form",
    "wait_f": "waiting for F after formation",
    "release": "release to MP",
    "merge": "MP to the lane change",
    "downstream": "lane change to the section's exit",
}
"""What each part means, for tables and figure legends."""

IdealS = Callable[[float, float], float]
"""Ideal time (s) of a ramp trip between two positions relative to MP (m), at the design speeds."""


@dataclass
class RampTrip:
    """The timestamps of one ramp vehicle's trip, as the controller saw them (NaN: not yet, or never)."""

    veh: str
    registered_s: float
    entry_s: float = math.nan
    """Front bumper at the start of the measured section (interpolated)."""
    stood_s: float = math.nan
    """First seen standing at a queue stop."""
    stood_x_m: float = math.nan
    formed_s: float = math.nan
    """First counted among n or more standing vehicles: its platoon had formed."""
    cycle: int = -1
    """Index of the cycle that released it."""
    release_s: float = math.nan
    """F's passage of SC in that cycle."""
    x0_m: float = math.nan
    """Where it stood at the release."""
    mp_s: float = math.nan
    merge_s: float = math.nan
    merge_x_m: float = math.nan
    late: bool = False
    """Missed the created gap and merged later."""
    exit_s: float = math.nan
    """Front bumper at the end of the measured section (interpolated)."""
    last_x_m: float = math.nan
    """Last position read, for interpolating the section's ends."""
    last_read_s: float = math.nan
    """Time of that read."""
    crossed_s: float = math.nan
    """Scratch: the latest crossing found."""
    alive: bool = True
    """Still in the network (False once a read found it gone, or teleported)."""


def parts_s(trip: RampTrip, ideal_s: IdealS, entry_x_m: float, exit_x_m: float) -> dict[str, float]:
    """The six parts of one trip's delay (s); NaN for parts whose end the vehicle has not reached.

    Part k is (t_k - t_(k-1)) minus the ideal time between the positions at t_(k-1) and t_k, so the
    parts sum to (exit - entry) minus the ideal time over the section: the measured delay.
    """
    stood = trip.stood_s
    formed = trip.formed_s if math.isfinite(trip.formed_s) else trip.release_s
    if not math.isfinite(stood):  # released without standing (cannot happen): no queue parts
        stood, formed = trip.release_s, trip.release_s
    stood_x = trip.stood_x_m if math.isfinite(trip.stood_x_m) else trip.x0_m
    points = [
        (trip.entry_s, entry_x_m),
        (stood, stood_x),
        (max(formed, stood), stood_x),
        (trip.release_s, trip.x0_m),
        (trip.mp_s, 0.0),
        (trip.merge_s, trip.merge_x_m),
        (trip.exit_s, exit_x_m),
    ]
    out: dict[str, float] = {}
    for name, (t0, x0), (t1, x1) in zip(PARTS, points[:-1], points[1:], strict=True):
        out[name] = (t1 - t0) - ideal_s(x0, x1) if math.isfinite(t0) and math.isfinite(t1) else math.nan
    return out


def model_parts(plan: Plan, params: PlannerParams) -> dict[str, float]:
    """The model's parts per platoon member, eqs. (12)-(20), averaged over j = 1..n (s).

    approach t_BR - S_BR / v_r; formation mean (n - j) / lambda; wait for F none (the platoon is
    released as it completes); release t_ACC - S / v_r; merge none; downstream t_CR - d' / v_O.
    They sum to ``plan.sum_ramp_delay_veh_s / plan.n``.
    """
    if not plan.feasible:
        return {name: math.nan for name in PARTS}
    lam = plan.ramp_vph / 3600.0
    t_br = params.v_r / params.b  # eq. (12)
    s_br = params.v_r**2 / (2 * params.b)  # eq. (13)
    return {
        "approach": t_br - s_br / params.v_r,
        "formation": (plan.n - 1) / (2 * lam),  # mean of eq. (14) over j
        "wait_f": 0.0,
        "release": plan.t_acc_s - plan.wait_position_m / params.v_r,  # eqs. (15), (17)
        "merge": 0.0,
        "downstream": params.d_prime / plan.v_c_mps - params.d_prime / params.v_o,  # eq. (18)
    }


def crossing(now_s: float, dt_s: float, x_prev: float, x_now: float, at: float) -> float | None:
    """Time a position moving from ``x_prev`` (``dt_s`` ago) to ``x_now`` passed ``at`` (linear)."""
    if math.isnan(x_prev) or math.isnan(x_now) or not (x_prev < at <= x_now):
        return None
    return now_s - dt_s + dt_s * (at - x_prev) / (x_now - x_prev)
