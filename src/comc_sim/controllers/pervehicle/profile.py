"""The per-vehicle strategies' maths: the energy-optimal cubic, its bounds, the schedule, the gap law.

Pure functions of positions, speeds and times (SI units), tested against hand-computed values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

RETIME_STEP_S = 0.1
"""A crossing time whose profile breaks a bound is moved later in steps of this (s)."""

RETIME_MAX_S = 60.0
"""... by at most this much; past it the schedule keeps the constrained time and the bounds clip (s)."""


@dataclass(frozen=True)
class Bounds:
    """What a controlled vehicle may do: speeds within [0, v_max], accelerations within [-b, a_max]."""

    v_max_mps: float
    a_max_mps2: float
    b_mps2: float


@dataclass(frozen=True)
class Cubic:
    """u(t) = a t + b from now: the unconstrained optimum of the integral of u^2 / 2 (a double integrator).

    x(t) = x0 + v0 t + b t^2 / 2 + a t^3 / 6 and v(t) = v0 + b t + a t^2 / 2 over [0, T].
    """

    a: float
    """Jerk (m/s^3)."""
    b: float
    """Acceleration now (m/s^2)."""
    v0_mps: float
    duration_s: float

    def speed_mps(self, t_s: float) -> float:
        """v(t)."""
        return self.v0_mps + self.b * t_s + 0.5 * self.a * t_s**2

    def extreme_speeds_mps(self) -> tuple[float, float]:
        """The lowest and the highest speed over [0, T] (at the ends or where u = 0)."""
        ends = [self.v0_mps, self.speed_mps(self.duration_s)]
        if self.a != 0.0:
            turn = -self.b / self.a
            if 0.0 < turn < self.duration_s:
                ends.append(self.speed_mps(turn))
        return min(ends), max(ends)

    def fits(self, bounds: Bounds) -> bool:
        """Whether speeds and accelerations stay within ``bounds`` (u is linear: its ends decide)."""
        u_end = self.b + self.a * self.duration_s
        if min(self.b, u_end) < -bounds.b_mps2 - 1e-9 or max(self.b, u_end) > bounds.a_max_mps2 + 1e-9:
            return False
        low, high = self.extreme_speeds_mps()
        return low >= -1e-9 and high <= bounds.v_max_mps + 1e-9


def cubic(dist_m: float, v0_mps: float, v_end_mps: float, duration_s: float) -> Cubic:
    """The cubic position profile that covers ``dist_m`` in ``duration_s``, from v0 to v_end.

    From x(T) - x0 = D and v(T) = v_m: a = 6 ((v0 + v_m) T - 2 D) / T^3, b = (v_m - v0) / T - a T / 2.
    """
    t = duration_s
    a = 6.0 * ((v0_mps + v_end_mps) * t - 2.0 * dist_m) / t**3
    b = (v_end_mps - v0_mps) / t - 0.5 * a * t
    return Cubic(a, b, v0_mps, t)


def free_time_s(dist_m: float, v0_mps: float, v_end_mps: float) -> float:
    """The time of the constant-acceleration profile from v0 to v_end over ``dist_m`` (a = 0 above) (s)."""
    return 2.0 * dist_m / max(v0_mps + v_end_mps, 1e-6)


def earliest_time_s(dist_m: float, v0_mps: float, v_end_mps: float, bounds: Bounds) -> float:
    """The shortest time to cover ``dist_m`` and end at v_end within the bounds (s).

    Accelerate at a_max to a peak (at most v_max), cruise, brake at b to v_end. A vehicle that cannot
    reach v_end, or cannot shed its speed to it, in ``dist_m``: the constant-acceleration time.
    """
    a, b, v_max = bounds.a_max_mps2, bounds.b_mps2, bounds.v_max_mps
    change = v_end_mps**2 - v0_mps**2
    need_m = change / (2 * a) if change > 0 else -change / (2 * b)
    if need_m > dist_m:
        return free_time_s(dist_m, v0_mps, v_end_mps)
    peak = math.sqrt((dist_m + v0_mps**2 / (2 * a) + v_end_mps**2 / (2 * b)) / (1 / (2 * a) + 1 / (2 * b)))
    peak = max(min(peak, v_max), v0_mps, v_end_mps)
    up_m, down_m = (peak**2 - v0_mps**2) / (2 * a), (peak**2 - v_end_mps**2) / (2 * b)
    cruise_s = max(0.0, dist_m - up_m - down_m) / peak if peak > 0 else 0.0
    return (peak - v0_mps) / a + (peak - v_end_mps) / b + cruise_s


def schedule_s(
    now_s: float, dist_m: float, v0_mps: float, v_end_mps: float, after_s: float, bounds: Bounds
) -> tuple[float, bool]:
    """A vehicle's merging-zone entry time and whether its profile keeps the bounds.

    The later of the earliest arrival within the bounds (:func:`earliest_time_s`) and ``after_s``
    (the predecessor's time plus the headway the source asks for); moved later by
    :data:`RETIME_STEP_S` until the cubic fits.
    """
    constrained = max(now_s + earliest_time_s(dist_m, v0_mps, v_end_mps, bounds), after_s)
    duration = constrained - now_s
    for k in range(int(RETIME_MAX_S / RETIME_STEP_S) + 1):
        trial = duration + k * RETIME_STEP_S
        if trial > 0.0 and cubic(dist_m, v0_mps, v_end_mps, trial).fits(bounds):
            return now_s + trial, True
    return constrained, False


def next_speed_mps(
    dist_m: float, v0_mps: float, v_end_mps: float, left_s: float, dt_s: float, bounds: Bounds
) -> float:
    """The speed to command for the next step: the cubic re-solved from now, then the bounds.

    With less than one step left (or none), v_end, within the bounds too: a late vehicle's speed
    set to v_m at once braked it at 10-12 m/s^2 (fifo-optimal, 1A, seed 1: 77 emergency brakes).
    """
    if left_s <= dt_s or dist_m <= 0.0:
        return clamp_speed_mps(v_end_mps, v0_mps, dt_s, bounds)
    profile = cubic(dist_m, v0_mps, v_end_mps, left_s)
    target = v0_mps + profile.b * dt_s + 0.5 * profile.a * dt_s**2
    return clamp_speed_mps(target, v0_mps, dt_s, bounds)


def clamp_speed_mps(target_mps: float, v_mps: float, dt_s: float, bounds: Bounds) -> float:
    """``target_mps`` within one step's acceleration bounds from ``v_mps`` and within [0, v_max]."""
    low = max(0.0, v_mps - bounds.b_mps2 * dt_s)
    high = min(bounds.v_max_mps, v_mps + bounds.a_max_mps2 * dt_s)
    return min(max(target_mps, low), max(low, high))


def follow_speed_mps(
    gap_m: float,
    v_mps: float,
    leader_mps: float,
    cc0_m: float,
    time_gap_s: float,
    relax_s: float,
    decel_mps2: float,
) -> float:
    """Speed that closes the gap to a (virtual) leader onto CC0 + h v in about ``relax_s``.

    v = v_leader + (gap - (CC0 + h v)) / relax, the constant-time-gap law in speed form, but never
    above the speed that can still be shed to the leader's at ``decel_mps2`` before the gap is down
    to CC0 + h v: a follower closing in fast begins braking early enough to stay behind.
    """
    room_m = gap_m - (cc0_m + time_gap_s * v_mps)
    shed = leader_mps + math.sqrt(2 * decel_mps2 * max(0.0, room_m))
    return min(leader_mps + room_m / relax_s, shed)


def queue_speed_mps(room_m: float, leader_mps: float, time_gap_s: float, decel_mps2: float) -> float:
    """The fastest speed v that keeps a gap of CC0 + h v (+ a margin) behind a slow leader, braking at a.

    The root of h v + (v^2 - v_l^2) / (2 a) = ``room_m`` (the gap less CC0 and the margin): from v
    the follower can still brake to the leader's speed at ``decel_mps2`` within the room, keeping h v
    (with a standing leader it stops at the margin).
    """
    room = max(0.0, room_m + leader_mps**2 / (2 * decel_mps2))
    return decel_mps2 * (math.sqrt(time_gap_s**2 + 2 * room / decel_mps2) - time_gap_s)


def crossing_time_s(now_s: float, x_m: float, point_m: float, speed_mps: float) -> float:
    """When a vehicle now at ``x_m`` passed ``point_m`` behind it, at its present speed (s)."""
    return now_s - (x_m - point_m) / max(speed_mps, 0.1) if math.isfinite(x_m) else now_s
