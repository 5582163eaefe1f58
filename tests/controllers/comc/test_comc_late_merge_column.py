"""Late mergers rolling up behind standing ones change in front of F only if F can stop behind them.

Adaptive peak, fixed plan, seed 8, t = 4613.1 s (the state below): ramp.424-427 of F's own cycle stood
or crept at their stops near the lane's end, 429-434 rolled up behind them at 1.3-14.4 m/s, and F
(main.2086) came by on the through lane at v_C. Front first, they changed one per step, each behind
the one just changed; held at the member's own speed, every gap behind passed, and F ran into
ramp.433 (:func:`comc_sim.controllers.comc.guards.stop_behind_gap_m`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from comc_sim.controllers.comc.guards import column_travel_m, merge_gap_m, stop_behind_gap_m
from comc_sim.controllers.comc.merge import Merging
from comc_sim.controllers.comc.queue import place_spacing_m
from comc_sim.controllers.comc.state import Counters, Member, MemberPhase
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for
from fake_facade import FakeFacade

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1800, 500)
F_MPS = 23.05
"""F's speed (v_C of the peak's plan, m/s)."""
F_X_M = 71.50
"""F's front bumper (m from MP)."""

COLUMN = [  # (id, m from MP, m/s) on the acceleration lane, front first (t = 4613.1 s)
    ("ramp.425", 231.13, 0.0),
    ("ramp.426", 223.26, 0.0),
    ("ramp.427", 215.13, 1.34),
    ("ramp.429", 201.50, 5.63),
    ("ramp.430", 185.17, 9.06),
    ("ramp.431", 163.94, 12.51),
    ("ramp.432", 141.91, 14.38),
    ("ramp.433", 119.50, 14.37),
    ("ramp.434", 97.46, 14.40),
]
FRONT = ("ramp.424", 239.0, 0.28)
"""Changed a step before, crawling away from the lane's end on the through lane."""


def _column() -> tuple[FakeFacade, Merging, list[Member]]:
    sim = FakeFacade()
    sim.add(FRONT[0], "main", FRONT[1], speed_mps=FRONT[2])  # on the through lane
    sim.add("main.2086", "main", F_X_M, speed_mps=F_MPS)
    merging = Merging(PLAN, PARAMS, place_spacing_m(PARAMS.length, PARAMS.cc0), 0.1, Counters())
    members = []
    for j, (veh, x_m, v_mps) in enumerate(COLUMN):
        sim.add(veh, "ramp", x_m, speed_mps=v_mps)
        m = Member(veh, j, -20.0, 0.0, 1.0, 0.0, phase=MemberPhase.LATE_MERGE, x_est_m=x_m)
        m.missed_gap = m.safe_speed = True
        members.append(m)
    return sim, merging, members


def _changed(sim: FakeFacade) -> list[str]:
    return [who for _, what, who in sim.log if what == "change_lane"]


def _rest_positions(column: list[tuple[float, float]]) -> list[float]:
    """Front bumpers at rest (m) of vehicles (front bumper m, m/s), front first, braking at b to a stop.

    Each stops CC0 behind the one ahead if that comes first: computed on positions, not on the
    rule's sums of gaps.
    """
    rests: list[float] = []
    for x_m, v_mps in column:
        rest = x_m + v_mps**2 / (2 * PARAMS.b)
        if rests:
            rest = min(rest, rests[-1] - PARAMS.length - PARAMS.cc0)
        rests.append(max(x_m, rest))
    return rests


def test_f_can_stop_behind_the_column_the_late_mergers_make() -> None:
    """Decision steps one after the other (positions frozen, as over the 0.8 s of the cascade).

    With the column rule ramp.425-430 change and 431 waits (it would leave F, braking at b after
    CC0 + CC1 v, 2.3 m short of stopping CC0 behind it where the column stops it). Without it
    425-433 changed, and F came to rest 37.7 m past that point behind ramp.433.
    """
    sim, merging, members = _column()
    for _ in range(len(members) + 3):
        for m in members:
            merging.merge_late(sim, m)
        sim.now_s = round(sim.now_s + 0.1, 6)
    changed = _changed(sim)
    assert changed[:4] == ["ramp.425", "ramp.426", "ramp.427", "ramp.429"]  # changes still happen
    lane = [FRONT[1:]] + [(x, v) for veh, x, v in COLUMN if veh in changed]
    last_rear_m = _rest_positions(lane)[-1] - PARAMS.length
    f_rest_m = F_X_M + PARAMS.cc1 * F_MPS + F_MPS**2 / (2 * PARAMS.b)
    assert f_rest_m <= last_rear_m - PARAMS.cc0
    assert merging.late_pending  # the rest wait, front first


def test_counted_at_its_own_speed_ramp_433_passed() -> None:
    """The rule before counted only the closing speed to the member: 43.6 m against 35.9 m needed."""
    gap_m = 119.50 - F_X_M - PARAMS.length
    assert merge_gap_m(F_MPS, 14.37, True, PARAMS, leader_free=False) < gap_m


def test_behind_a_flowing_through_lane_a_rolling_late_merger_still_changes() -> None:
    """2C, seed 4, t = 5601.7 s: ramp.781 at 18.9 m/s, 20.9 m behind ramp.780 at 17.5, F 92.5 m behind.

    Counted as standing it would have needed 118.8 m, waited for its stop and the run diverged
    (ramp delay 99.9 -> 122.0 s); the column, flowing, lets it travel 75 m, and it needs 43.5 m.
    """
    sim = FakeFacade()
    merging = Merging(PLAN, PARAMS, place_spacing_m(PARAMS.length, PARAMS.cc0), 0.1, Counters())
    sim.add("ramp.781", "ramp", 4.64, speed_mps=18.87)
    sim.add("ramp.780", "main", 4.64 + PARAMS.length + 20.9, speed_mps=17.54)
    sim.add("main.2801", "main", 4.64 - PARAMS.length - 92.5, speed_mps=F_MPS)
    member = Member("ramp.781", 15, -20.0, 0.0, 1.0, 0.0, phase=MemberPhase.LATE_MERGE, x_est_m=4.64)
    member.missed_gap = member.safe_speed = True
    merging.merge_late(sim, member)
    assert _changed(sim) == ["ramp.781"]


def test_column_travel_of_a_standing_column_is_its_gaps_above_cc0() -> None:
    column = [(10.0, 0.0), (3.5, 0.0), (3.5, 0.0)]
    assert column_travel_m(column, PARAMS) == pytest.approx(10.0 - 1.5)


def test_column_travel_counts_a_standing_vehicle_further_on() -> None:
    """A leader at 20 m/s could brake for 72.7 m, but the one 30 m ahead of it stands."""
    column = [(20.0, 20.0), (30.0, 0.0)]
    assert column_travel_m(column, PARAMS) == pytest.approx(20.0 - 1.5 + 30.0 - 1.5)


def test_column_travel_reads_only_as_far_as_it_can_matter() -> None:
    read: list[int] = []

    def column() -> Iterator[tuple[float, float]]:
        for k in range(20):
            read.append(k)
            yield (5.0 if k == 0 else 30.0), 0.0

    assert column_travel_m(column(), PARAMS) == pytest.approx(3.5)
    assert read == [0, 1]  # the second's gap alone exceeds what the first leaves


def test_column_travel_with_nothing_ahead_is_unbounded() -> None:
    assert math.isinf(column_travel_m([], PARAMS))


@pytest.mark.parametrize("travel_m", [0.0, 40.0])
def test_stop_behind_gap(travel_m: float) -> None:
    expected = 1.5 + 0.9 * F_MPS + F_MPS**2 / 5.5 - travel_m
    assert stop_behind_gap_m(F_MPS, travel_m, PARAMS) == pytest.approx(expected, rel=1e-12)
