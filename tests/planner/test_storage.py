"""Constraint f, the ramp's storage: the queue of 2 n standstill places must fit between WP and the entry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from comc_sim.planner.bruteforce import solve_bruteforce
from comc_sim.planner.inputs import PlannerParams, load_paper
from comc_sim.planner.model import Model, plan_for, solve

PAPER = load_paper()
RAMP_M = 700.0
"""The paper's ramp (and the built-in corridor's)."""


def stored(ramp_m: float = RAMP_M) -> PlannerParams:
    return dataclasses.replace(PAPER.params, ramp_m=ramp_m)


def places_left(params: PlannerParams, n: int, wp_m: float) -> float:
    """Standstill places between WP and S_BR from the entry, less the 2 n the queue needs (direct)."""
    s_br = params.v_r**2 / (2 * params.b)
    assert params.ramp_m is not None
    return (params.ramp_m - s_br - wp_m) / (params.length + params.cc0) - 2 * n


def test_table_iv_is_the_same_plan_on_the_papers_ramp_and_f_does_not_bind() -> None:
    for row in PAPER.table4:
        free = plan_for(PAPER.params, row.demand.main_vph, row.demand.ramp_vph)
        plan = plan_for(stored(), row.demand.main_vph, row.demand.ramp_vph)
        assert (plan.n, plan.v_c_mps, plan.d_m) == (free.n, free.v_c_mps, free.d_m), row.name
        assert "f: ramp storage" not in plan.binding
        assert plan.queue_places >= 2 * plan.n
    tightest = plan_for(stored(), 1800, 500)  # 2C: 34.4 places for a queue of 30
    assert tightest.queue_places == pytest.approx(34.4, abs=0.05) and tightest.n == 15


def test_where_f_binds_the_plan_keeps_the_queue_on_the_ramp_at_a_cost() -> None:
    free, plan = plan_for(PAPER.params, 2200, 400), plan_for(stored(), 2200, 400)
    assert places_left(stored(), free.n, free.wait_position_m) < 0  # 26.3 places for 28
    assert "f: ramp storage" in plan.binding
    assert places_left(stored(), plan.n, plan.wait_position_m) == pytest.approx(0.0, abs=1e-3)
    assert plan.d_m < free.d_m and plan.delay_veh_s_per_h > free.delay_veh_s_per_h


@pytest.mark.parametrize(("main", "ramp"), [(2000, 500), (1600, 600), (1200, 700)])
def test_demand_only_a_longer_ramp_could_queue_is_infeasible_and_says_so(main: float, ramp: float) -> None:
    """The benefit map's stalls: plans without f whose n outgrow the 700 m ramp."""
    assert plan_for(PAPER.params, main, ramp).feasible
    plan = plan_for(stored(), main, ramp)
    assert not plan.feasible and "does not fit on the 700 m ramp" in plan.reason
    assert plan_for(stored(3000.0), main, ramp).feasible  # a long enough ramp holds it


@pytest.mark.parametrize("ramp_m", [400.0, 700.0, 1000.0])
def test_breakpoint_solver_finds_the_brute_force_optimum_with_f(ramp_m: float) -> None:
    params, bound = stored(ramp_m), 0
    for main in (1000.0, 1600.0, 2200.0):
        for ramp in (200.0, 400.0, 600.0):
            model = Model(params, main / 3600, ramp / 3600)
            fast, brute = solve(model), solve_bruteforce(model)
            assert fast.feasible == brute.feasible, (main, ramp)
            if not fast.feasible:
                continue
            bound += "f: ramp storage" in fast.binding
            assert fast.n == brute.n and fast.delay_veh_s_per_h <= brute.delay_veh_s_per_h * (1 + 1e-3)
            left = places_left(params, fast.n, fast.wait_position_m)
            assert left >= -1e-3 and fast.queue_places >= 2 * fast.n - 1e-3
    assert bound > 0 or ramp_m >= 1000.0  # the grid reaches f on the shorter ramps


def test_storage_bound_is_the_d_where_wp_meets_the_queue() -> None:
    model = Model(stored(), 1800 / 3600, 500 / 3600)
    n, v_c = np.array([5.0, 15.0]), np.array([25.0, 23.0])
    d = model.d_storage_bound(n, v_c)
    wp = v_c * (d / v_c - n * model.h_c(v_c)) / 2  # eqs. (15), (17)
    np.testing.assert_allclose(wp + model.queue_room_m(n), RAMP_M)


def test_runs_plan_with_f_on_the_scenarios_ramp_unless_told_not_to() -> None:
    from comc_sim.controllers import CONTROLLERS
    from comc_sim.corridor.scenario import load_scenario

    demand = (("demand.main_vph", 2000.0), ("demand.ramp_vph", 500.0))
    stored = load_scenario("2C", overrides=(*demand, ("network.ramp_m", 650.0)))
    assert stored.planner_params().ramp_m == 650.0  # constraint f by default, on the scenario's ramp
    paper = load_scenario("2C", overrides=(*demand, ("planner.ramp_storage", False)))
    assert paper.planner_params().ramp_m is None  # the paper's model when asked
    assert CONTROLLERS["comc-oracle"](paper, 1).active  # type: ignore[attr-defined]
    ctl = CONTROLLERS["comc-oracle"](stored, 1)
    assert not ctl.active and "does not fit on the 650 m ramp" in ctl.inactive_reason  # type: ignore[attr-defined]
