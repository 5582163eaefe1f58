"""The anticipation maths (pure): standing times, SC passages, the gap a candidate admits, the choice."""

from __future__ import annotations

import math

import pytest

from comc_sim.controllers.comc.anticipation import (
    Candidate,
    choose,
    formation_time_s,
    gap_admits,
    sc_passage_s,
    stand_time_s,
    standing_by,
)
from comc_sim.controllers.comc.facilitator import needed_headway_s
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1600, 300)  # 1A: n = 4
V_R, B, A = PARAMS.v_r, PARAMS.b, PARAMS.a_max


def test_a_cruising_vehicle_stands_after_cruise_plus_braking() -> None:
    # 300 m at v_r, of which v_r^2 / 2b = 50.5 m braking (v_r / b = 6.06 s), the rest cruised
    braking_m = V_R**2 / (2 * B)
    expected = 10.0 + (300.0 - braking_m) / V_R + V_R / B
    assert stand_time_s(10.0, -600.0, V_R, -300.0, V_R, A, B) == pytest.approx(expected, abs=1e-9)


def test_a_vehicle_already_braking_covers_the_rest_uniformly() -> None:
    # 20 m left at 10 m/s: uniform deceleration to the stop takes 2 * 20 / 10 = 4 s
    assert stand_time_s(0.0, -120.0, 10.0, -100.0, V_R, A, 2.5) == pytest.approx(4.0)


def test_a_standing_vehicle_moving_up_accelerates_then_brakes() -> None:
    # from rest, 8 m to go: triangle profile, a = b = 2.75: t = 2 sqrt(d / a)
    assert stand_time_s(0.0, -108.0, 0.0, -100.0, V_R, A, A) == pytest.approx(2 * math.sqrt(8.0 / A))


def test_at_its_stop_it_stands_now() -> None:
    assert stand_time_s(5.0, -100.0, 0.0, -100.0, V_R, A, B) == 5.0


def test_formation_is_the_latest_of_the_first_n_and_needs_n() -> None:
    assert formation_time_s([3.0, 9.0, 5.0, 20.0, 1.0], 3) == 9.0
    assert formation_time_s([3.0, 9.0], 3) is None


def test_standing_by_counts_from_the_head_only() -> None:
    assert standing_by([1.0, 2.0, 9.0, 3.0], 5.0) == 2  # the third is not there yet: the fourth waits too
    assert standing_by([1.0, 2.0], 0.5) == 0


def test_sc_passage_counts_the_braking_to_v_c() -> None:
    v_o, v_c, a_f = PARAMS.v_o, PLAN.v_c_mps, 1.0
    braking_m = (v_o**2 - v_c**2) / (2 * a_f)
    x = -PLAN.d_m - braking_m - 500.0
    expected = 500.0 / v_o + 2 * braking_m / (v_o + v_c)  # 500 m at v_O, then linear to v_C
    assert sc_passage_s(0.0, x, v_o, -PLAN.d_m, v_c, a_f) == pytest.approx(expected)


def test_gap_admits_n_exactly_at_the_headway_rule() -> None:
    spare = PLAN.g_require_s - PLAN.n * PLAN.h_c_s
    needed = needed_headway_s(PLAN, PARAMS)
    args = (PLAN.d_m, PLAN.v_c_mps, PARAMS.v_o, spare, PLAN.h_c_s)
    assert gap_admits(needed + 1e-6, *args) == PLAN.n
    assert gap_admits(needed - 0.01, *args) == PLAN.n - 1
    assert gap_admits(needed + 3 * PLAN.h_c_s + 1e-6, *args) == PLAN.n + 3


def c(veh: str, sc_s: float, admits: int, expected: int = 4) -> Candidate:
    return Candidate(veh, sc_s, admits, expected)


def test_choose_prefers_the_gap_that_admits_the_whole_platoon_within_the_window() -> None:
    cands = [c("a", 9.0, 9), c("b", 10.0, 4, expected=6), c("c", 12.0, 7, expected=6), c("d", 30.0, 9)]
    # "a" passes SC before the platoon is ready; "b" qualifies first but admits only n of the 6;
    # "c", 2 s later, admits all 6
    assert [x.veh for x in choose(cands, 9.5, 4)] == ["c", "b", "d"]


def test_choose_falls_back_to_the_first_that_qualifies() -> None:
    cands = [c("b", 10.0, 4, expected=6), c("c", 16.0, 7, expected=6)]  # "c" is outside the 5 s window
    assert [x.veh for x in choose(cands, 9.5, 4)] == ["b", "c"]


def test_choose_never_takes_a_gap_too_short_for_n() -> None:
    assert choose([c("a", 10.0, 3), c("b", 11.0, 2)], 9.0, 4) == []
