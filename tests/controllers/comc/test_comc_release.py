"""Step 4 of CoMC as pure functions: platoon size, planned trajectories, launch rates, the jam test."""

from __future__ import annotations

import math

import pytest

from comc_sim.controllers.comc.release import (
    JAM_AREA_M,
    feasible,
    launch,
    merge_area_jammed,
    min_planned_gap_m,
    plan_members,
    platoon_size,
)
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1800, 500)  # 2C: n = 15


@pytest.fixture
def platoon() -> list[object]:
    """The plan's n members standing 8 m apart from WP, F at SC at t = 50 s."""
    xs = [-PLAN.wait_position_m - 8.0 * j for j in range(PLAN.n)]
    t_sc = 50.0
    return plan_members([f"r{j}" for j in range(PLAN.n)], xs, t_sc + PLAN.d_m / PLAN.v_c_mps, t_sc, 0.1, PLAN)


def test_without_a_leader_the_plan_takes_n_or_the_waiting_up_to_the_extra() -> None:
    assert platoon_size(PLAN, 10, PLAN.n, None, math.nan) == PLAN.n
    assert platoon_size(PLAN, 10, PLAN.n + 4, None, math.nan) == PLAN.n + 4
    assert platoon_size(PLAN, 3, PLAN.n + 4, None, math.nan) == PLAN.n + 3
    assert platoon_size(PLAN, 0, PLAN.n + 4, None, math.nan) == PLAN.n


def test_a_slower_leader_ahead_of_f_calls_the_release_off() -> None:
    assert platoon_size(PLAN, 10, PLAN.n, 100.0, PLAN.v_c_mps - 0.5) == 0


def test_the_predicted_gap_bounds_the_platoon() -> None:
    spare = PLAN.g_require_s - PLAN.n * PLAN.h_c_s
    gap_for_five = spare + 5 * PLAN.h_c_s + 0.01
    assert platoon_size(PLAN, 10, PLAN.n, gap_for_five, PLAN.v_c_mps) == 5
    assert platoon_size(PLAN, 10, PLAN.n, PLAN.g_create_s, PLAN.v_c_mps) == PLAN.n  # the planned gap


def test_members_pass_mp_h_c_apart_the_leader_on_eq_16(platoon: list[object]) -> None:
    members = platoon
    t_f = 50.0 + PLAN.d_m / PLAN.v_c_mps
    assert [m.mp_target_s for m in members] == pytest.approx(  # type: ignore[attr-defined]
        [t_f - (PLAN.n - j) * PLAN.h_c_s for j in range(PLAN.n)], abs=1e-9
    )
    lead = members[0]
    assert lead.accel_mps2 == pytest.approx(PLAN.a_mps2, rel=1e-9)  # type: ignore[attr-defined]
    assert lead.start_s == pytest.approx(50.0, abs=1e-6)  # type: ignore[attr-defined]
    assert feasible(members, PLAN, PARAMS)  # type: ignore[arg-type]


def test_a_platoon_released_late_starts_at_once_and_cruises_before_mp() -> None:
    xs = [-PLAN.wait_position_m - 8.0 * j for j in range(4)]
    now = 70.0  # after the eq. (16) start of a platoon of four (62.7 s)
    members = plan_members(["a", "b", "c", "d"], xs, 50.0 + PLAN.d_m / PLAN.v_c_mps, now, 0.1, PLAN)
    assert members[0].start_s == pytest.approx(now)
    assert all(m.cruise_s < m.mp_target_s for m in members)
    assert members[0].accel_mps2 > PLAN.a_mps2


def test_min_planned_gap_of_two_members_at_v_c_h_c_apart() -> None:
    xs = [-100.0, -110.0]
    members = plan_members(["a", "b"], xs, 200.0, 200.0 - 100.0 / PLAN.v_c_mps * 2 - PLAN.h_c_s, 0.1, PLAN)
    # once both cruise at v_C they are h_C apart: v_C h_C front to front
    gap = min_planned_gap_m(members, PLAN.v_c_mps, PARAMS.length, 0.01)
    assert gap <= PLAN.v_c_mps * PLAN.h_c_s - PARAMS.length + 1e-6


def test_launch_covers_the_distance_to_mp_in_sumo_steps() -> None:
    xs = [-200.0]
    (m,) = plan_members(["a"], xs, 100.0 + 400.0 / PLAN.v_c_mps + PLAN.h_c_s, 100.0, 0.1, PLAN)
    assert math.isnan(m.cruise_s)  # the eq. (16) profile
    accel, duration = launch(m, m.start_s, 0.1, PLAN.v_c_mps)
    steps = (m.mp_target_s - m.start_s) / 0.1
    # SUMO: x advances by v(t + dt) dt, so N steps at a cover a dt^2 N (N + 1) / 2
    assert accel * 0.01 * steps * (steps + 1) / 2 == pytest.approx(200.0, rel=1e-9)
    assert duration == pytest.approx(math.ceil(steps - 1e-9) * 0.1)
    assert accel == pytest.approx(PLAN.v_c_mps**2 / 400.0, rel=0.01)  # v_C^2 / 2D within 1 %


def test_jam_only_counts_slow_vehicles_inside_the_area() -> None:
    slow = 0.4 * PLAN.v_c_mps
    assert not merge_area_jammed([(JAM_AREA_M[1] + 1.0, slow), (JAM_AREA_M[0] - 1.0, slow)], PLAN.v_c_mps)
    assert merge_area_jammed([(0.0, PLAN.v_c_mps), (100.0, slow)], PLAN.v_c_mps)
    assert not merge_area_jammed([(100.0, 0.6 * PLAN.v_c_mps)], PLAN.v_c_mps)
