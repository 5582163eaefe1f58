"""Anticipated appointment (pure): when the platoon will stand, when F will pass SC, which F to take.

A connected system knows each ramp vehicle from its registration at ramp entry, so when the n-th
will stand at its queue place is predictable from its position and speed; and each mainline
vehicle's passage of SC from its own. F is then chosen so that it reaches SC just as the platoon
is complete (not only once it is), and among the vehicles passing SC then, the one whose gap ahead
admits the whole predicted platoon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MIN_SPEED_MPS = 1.0
"""Speeds below this count as this when predicting a passage (m/s)."""

STOP_APPROACH_DECEL_MPS2 = 0.8
"""Deceleration with which a ramp vehicle is predicted to approach its stop (m/s^2). SUMO's W99
does not brake at b for a stop: it slows at about 0.85-0.95 m/s^2 from some 150 m before it
(1A, FCD), so a vehicle stands about 10 s after it would braking at b; predicted at b, one in five
anticipated platoons missed its n-th member at F's passage of SC (1A, 3 seeds x 3600 s). The
prediction errs on the late side: an F a second late costs less than a member left behind."""

READY_MARGIN_S = 1.0
"""F is chosen to pass SC at least this long after the platoon's predicted completion (s): the
standing time of a vehicle braking onto its stop is predicted to about half a second (SUMO's stop
approach, read twice a second)."""

CHOICE_WINDOW_S = 5.0
"""Candidates passing SC within this long after the first eligible one are compared for their gap (s):
about two mainline headways; waiting longer for a wider gap costs every waiting member."""

APPOINT_LEAD_S = 2.0
"""The chosen vehicle is appointed once it is this close (s) to the point where it must begin to
brake: until then the choice is revised on every queue call with fresher predictions, and the
queue is frozen (nobody moves up) only from the appointment on."""


def stand_time_s(
    now_s: float,
    x_m: float,
    speed_mps: float,
    stop_x_m: float,
    v_max_mps: float,
    accel_mps2: float,
    decel_mps2: float,
) -> float:
    """Predicted time at which a vehicle at ``x_m`` and ``speed_mps`` stands at its stop ``stop_x_m``.

    It accelerates at ``accel_mps2`` up to ``v_max_mps`` (or as far as the distance allows), cruises,
    and brakes at ``decel_mps2`` onto the stop, as SUMO drives to a stop at the vehicle's decel (= b).
    A vehicle at its stop already stands (``now_s``).
    """
    dist = stop_x_m - x_m
    v = max(speed_mps, 0.0)
    if dist <= 0.0:
        return now_s
    braking_m = v * v / (2 * decel_mps2)
    if braking_m >= dist:  # already braking: a uniform deceleration over what is left
        return now_s + 2 * dist / max(v, MIN_SPEED_MPS)
    # the top speed reached on a triangle profile, capped at v_max
    v_top = math.sqrt((2 * dist + v * v / accel_mps2) / (1 / accel_mps2 + 1 / decel_mps2))
    v_top = min(max(v_top, v), max(v_max_mps, v))
    up_m = (v_top * v_top - v * v) / (2 * accel_mps2)
    down_m = v_top * v_top / (2 * decel_mps2)
    cruise_m = max(0.0, dist - up_m - down_m)
    return now_s + (v_top - v) / accel_mps2 + cruise_m / max(v_top, MIN_SPEED_MPS) + v_top / decel_mps2


MOVE_UP_SAMPLES = 200
"""The queue's latest moves up (distance, queue index, duration) the move-up time is fitted on."""

MOVE_UP_MIN_SAMPLES = 10
"""Fewer samples than this: a move up is not predicted (the vehicle must stand first)."""

MOVE_UP_QUANTILE = 0.9
"""The prediction adds this quantile of the fit's residuals: late rather than early."""


@dataclass(frozen=True)
class MoveUpFit:
    """A queue's move-up fit (:func:`fit_move_ups`): duration = c0 + c1 sqrt(distance) + c2 index."""

    c0: float
    c1: float
    c2: float
    margin_s: float
    """The ``MOVE_UP_QUANTILE`` of the fit's residuals, added to every prediction (s)."""

    def duration_s(self, dist_m: float, index: int) -> float:
        """Predicted time from a move-up command over ``dist_m`` at queue ``index`` to standing (s)."""
        here = self.c0 + self.c1 * math.sqrt(max(dist_m, 0.0)) + self.c2 * index
        return max(0.0, here + self.margin_s)


def fit_move_ups(samples: list[tuple[float, int, float]]) -> MoveUpFit | None:
    """The move-up time fitted on the queue's own latest moves up; None with too few of them.

    W99 starts a queue moving up one vehicle after the other, so the time grows with the queue
    index as well as with the distance: the last ``MOVE_UP_SAMPLES`` of (distance m, queue index,
    duration s) are fitted by least squares as duration = c0 + c1 sqrt(distance) + c2 index, and
    the ``MOVE_UP_QUANTILE`` of the residuals is added. None with fewer than ``MOVE_UP_MIN_SAMPLES``.
    """
    if len(samples) < MOVE_UP_MIN_SAMPLES:
        return None
    data = np.asarray(samples[-MOVE_UP_SAMPLES:], dtype=float)
    design = np.column_stack([np.ones(len(data)), np.sqrt(np.maximum(data[:, 0], 0.0)), data[:, 1]])
    coef, *_ = np.linalg.lstsq(design, data[:, 2], rcond=None)
    residual = data[:, 2] - design @ coef
    margin = float(np.quantile(residual, MOVE_UP_QUANTILE))
    return MoveUpFit(float(coef[0]), float(coef[1]), float(coef[2]), margin)


def formation_time_s(stand_times_s: list[float], n: int) -> float | None:
    """When the first n queue vehicles all stand (the latest of their standing times); None if fewer."""
    if len(stand_times_s) < n:
        return None
    return max(stand_times_s[:n])


def standing_by(stand_times_s: list[float], t_s: float) -> int:
    """How many vehicles from the queue's front stand by ``t_s`` (consecutively from the head)."""
    count = 0
    for t in stand_times_s:
        if t > t_s:
            break
        count += 1
    return count


def sc_passage_s(
    now_s: float, x_m: float, speed_mps: float, sc_x_m: float, v_c_mps: float, decel_mps2: float
) -> float:
    """Predicted passage of SC by a mainline vehicle appointed as F.

    It drives on at its speed, then brakes at ``decel_mps2`` so as to reach v_C exactly at SC
    (:meth:`Facilitation.approach_sc`).
    """
    v = max(speed_mps, MIN_SPEED_MPS)
    braking_m = max(0.0, (v * v - v_c_mps * v_c_mps) / (2 * decel_mps2))
    to_sc = sc_x_m - x_m
    if to_sc <= braking_m:
        return now_s + 2 * max(to_sc, 0.0) / (v + v_c_mps)
    return now_s + (to_sc - braking_m) / v + 2 * braking_m / (v + v_c_mps)


def gap_admits(
    headway_s: float, d_m: float, v_c_mps: float, v_o_mps: float, spare_s: float, h_c_s: float
) -> int:
    """Members the gap ahead of a candidate F admits if its leader keeps v_O (constraint a).

    The gap at MP is the headway ahead of F plus d / v_C - d / v_O (eq. 23); a platoon of k needs
    k h_C plus the plan's spare (G_require - n h_C, eq. 24).
    """
    gap_s = headway_s + d_m / v_c_mps - d_m / v_o_mps
    return max(0, math.floor((gap_s - spare_s) / h_c_s + 1e-9))


@dataclass(frozen=True)
class Candidate:
    """An upcoming mainline vehicle as a possible F."""

    veh: str
    sc_s: float
    """Predicted passage of SC."""
    admits: int
    """Members its gap ahead admits (:func:`gap_admits`); a large number with no leader."""
    expected: int
    """Members predicted to stand in the queue by its passage of SC (at most n + extra)."""


def choose(
    candidates: list[Candidate], ready_s: float, n: int, window_s: float = CHOICE_WINDOW_S
) -> list[Candidate]:
    """The candidates in the order they are to be asked (a refusal passes the request on).

    Only those passing SC at or after ``ready_s`` (the platoon complete, and constraint b) whose gap
    admits n (the headway rule) are eligible. Within ``window_s`` of the first eligible passage, the
    first whose gap admits the whole platoon predicted by then comes first; the rest follow in the
    order they pass SC.
    """
    eligible = sorted((c for c in candidates if c.sc_s >= ready_s and c.admits >= n), key=lambda c: c.sc_s)
    if not eligible:
        return []
    first_s = eligible[0].sc_s
    best = next((c for c in eligible if c.sc_s <= first_s + window_s and c.admits >= c.expected), None)
    if best is None:
        return eligible
    return [best, *(c for c in eligible if c is not best)]
