"""Theory tier: the planner against the paper's equations, Table IV and an independent brute force."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from comc_sim.config import ConfigError
from comc_sim.planner.bruteforce import solve_bruteforce
from comc_sim.planner.inputs import (
    SECONDS_PER_HOUR,
    PlannerParams,
    Table4Row,
    default_params,
    kmh_to_mps,
    load_paper,
    mps_to_kmh,
)
from comc_sim.planner.model import Model, Plan, plan_for, solve

PAPER = load_paper()
PARAMS = PAPER.params


def model(main_vph: float, ramp_vph: float, variant: str = "tabulated") -> Model:
    return Model(PARAMS, main_vph / SECONDS_PER_HOUR, ramp_vph / SECONDS_PER_HOUR, variant)  # type: ignore[arg-type]


def test_paper_toml_is_table_iii() -> None:
    assert default_params() == PARAMS
    assert mps_to_kmh(PARAMS.v_o) == pytest.approx(120.0)
    assert PARAMS.d_prime == 457.2
    assert [r.name for r in PAPER.table4] == ["1A", "1B", "1C", "2A", "2B", "2C"]


@pytest.mark.parametrize("row", PAPER.table4, ids=lambda r: r.name)
def test_table_iv_reproduced_by_default_variant(row: Table4Row) -> None:
    plan = plan_for(PARAMS, row.demand.main_vph, row.demand.ramp_vph)
    assert plan.feasible
    assert plan.n == row.paper.n
    assert abs(mps_to_kmh(plan.v_c_mps) - row.paper.v_c_kmh) <= 1.0
    assert abs(plan.d_m - row.paper.d_m) / row.paper.d_m <= 0.03


def test_printed_variant_does_not_reproduce_2c() -> None:
    """The finding documented in docs/planner.md: eqs. (23)-(24) as printed give n = 13 for 2C."""
    plan = plan_for(PARAMS, 1800, 500, "printed")
    assert plan.n == 13


def test_w99_state_c_matches_hand_computation() -> None:
    """Eq. (26) at 80 km/h: s = 1.5 + 4.37 + 0.9 * 22.22 = 25.87 m, h = 1.164 s, q = 3092 veh/h."""
    m = model(1800, 500)
    v = kmh_to_mps(80.0)
    assert float(m.fd.spacing_m(v)) == pytest.approx(25.87, abs=1e-3)
    assert float(m.h_c(v)) == pytest.approx(25.87 / v, rel=1e-12)
    # eq. (4) with q_O = 0.5 veh/s, k_O = 0.5 / 33.33 = 0.015 veh/m
    q_c, k_c = v / 25.87, 1 / 25.87
    assert float(m.omega(v)) == pytest.approx((q_c - 0.5) / (k_c - 0.015), rel=1e-9)


CASES = [
    (1600, 300, 4, kmh_to_mps(96.67), 624.0),
    (1800, 500, 15, kmh_to_mps(82.25), 1266.0),
    (1200, 200, 3, kmh_to_mps(90), 800),
]


@pytest.mark.parametrize(("main", "ramp", "n", "v_c", "d"), CASES)
def test_closed_forms_equal_per_vehicle_sums(main: float, ramp: float, n: int, v_c: float, d: float) -> None:
    m = model(main, ramp)
    m_int = int(m.m_exact(d, v_c))
    assert m_int == math.ceil(float(m.m_relaxed(d, v_c)))
    per_vehicle_main = float(np.sum(m.main_delays(d, v_c, m_int)))
    assert float(m.sum_main_delay(d, v_c, m_int)) == pytest.approx(per_vehicle_main, rel=1e-12)
    assert float(m.sum_ramp_delay(n, d, v_c)) == pytest.approx(
        float(np.sum(m.ramp_delays(n, d, v_c))), rel=1e-12
    )
    # eq. (28): the quadratic in d equals (27) with m relaxed, at several d
    a, b, c = m.quadratic(n, v_c)
    for dd in (d * 0.5, d, d * 1.7):
        assert float(a) * dd**2 + float(b) * dd + float(c) == pytest.approx(
            float(m.objective(n, dd, v_c)), rel=1e-10
        )


def test_eq_28_coefficients_as_printed() -> None:
    """A and B of eq. (28), typed in from the paper, equal ours (w_m = w_r = 1)."""
    m = model(1800, 500)
    n, v_c = 15, kmh_to_mps(82.25)
    lam, v_o, h_o, d_p, v_r = m.lam, m.v_o, m.h_o, PARAMS.d_prime, PARAMS.v_r
    w = float(m.omega(v_c))
    a_paper = 3600 * lam * (v_o - v_c) * (v_o - w) / (2 * n * v_o**2 * v_c * w * h_o)
    b_paper = 3600 * lam * (v_o - v_c) * (2 * d_p * (v_o - w) + v_o * w * h_o) / (
        2 * n * v_o**2 * v_c * w * h_o
    ) + 3600 * lam * (1 / v_c - 1 / (2 * v_r))
    a, b, _ = m.quadratic(n, v_c)
    assert float(a) == pytest.approx(a_paper, rel=1e-12)
    assert float(b) == pytest.approx(b_paper, rel=1e-12)


def test_m_is_the_count_of_vehicles_meeting_the_shockwave() -> None:
    """Eqs. (8)-(10): vehicle m has T_m < T_sw and vehicle m + 1 has T_{m+1} >= T_sw."""
    m = model(1800, 500)
    for d, v_c in [(1266.0, kmh_to_mps(82.25)), (600.0, kmh_to_mps(95.0))]:
        count = int(m.m_exact(d, v_c))
        t_sw = float(m.t_sw(d, v_c))
        arrival = [(i - 1) * m.h_o + (d + PARAMS.d_prime) / m.v_o for i in (count, count + 1)]  # eq. (9)
        assert arrival[0] < t_sw <= arrival[1]


DEMAND_GRID = [(q, r) for q in (800, 1200, 1600, 1800, 2000, 2300) for r in (150, 300, 450, 600)]


@pytest.mark.parametrize("variant", ["tabulated", "printed"])
@pytest.mark.parametrize(("main", "ramp"), DEMAND_GRID)
def test_breakpoint_solver_finds_the_brute_force_optimum(main: float, ramp: float, variant: str) -> None:
    m = model(main, ramp, variant)
    fast, brute = solve(m), solve_bruteforce(m)
    assert fast.feasible == brute.feasible
    if not fast.feasible:
        return
    assert fast.n == brute.n
    assert fast.delay_veh_s_per_h == pytest.approx(brute.delay_veh_s_per_h, rel=1e-3)
    # the grid can only approach the breakpoint from the feasible side: it never beats the solver
    assert fast.delay_veh_s_per_h <= brute.delay_veh_s_per_h * (1 + 1e-9)


def assert_constraints_hold(plan: Plan, params: PlannerParams) -> None:
    tol = 1e-6
    assert plan.g_create_s >= plan.g_require_s * (1 - tol)  # a
    assert plan.cycle_s >= plan.t_sw_s * (1 - tol)  # b
    assert plan.v_c_mps >= params.v_crit * (1 - tol)  # c
    assert plan.a_mps2 <= params.a_max * (1 + tol)  # d
    assert plan.n >= 1 and plan.v_c_mps < params.v_o and plan.d_m > 0  # e, eq. (25)
    assert plan.t_acc_s > 0 and plan.wait_position_m > 0
    assert plan.a_mps2 == pytest.approx(
        plan.v_c_mps**2 / (plan.d_m - plan.n * plan.h_c_s * plan.v_c_mps), rel=1e-9
    )  # eq. (16)
    assert plan.wait_position_m == pytest.approx(
        (plan.d_m - plan.n * plan.h_c_s * plan.v_c_mps) / 2, rel=1e-9
    )


@pytest.mark.parametrize("variant", ["tabulated", "printed"])
def test_constraints_hold_at_every_returned_plan(variant: str) -> None:
    plans = 0
    for main in range(200, 3301, 100):
        for ramp in range(50, 1201, 50):
            plan = solve(model(main, ramp, variant))
            if plan.feasible:
                assert_constraints_hold(plan, PARAMS)
                plans += 1
    assert plans > 300


def test_infeasible_demand_says_why() -> None:
    plan = plan_for(PARAMS, 1800, 1500)
    assert not plan.feasible
    assert "1500 veh/h" in plan.reason and "more than CoMC can serve" in plan.reason
    assert plan.as_json()["feasible"] is False


@pytest.mark.parametrize(
    ("main", "ramp", "needle"),
    [
        (0, 300, "mainline flow must be positive"),
        (-100, 300, "mainline flow must be positive"),
        (1800, 0, "ramp flow must be positive"),
        (1800, -5, "ramp flow must be positive"),
        (3346, 300, "capacity"),
        (5000, 300, "capacity"),
    ],
)
def test_bad_demand_is_a_clear_error(main: float, ramp: float, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        plan_for(PARAMS, main, ramp)


def test_v_crit_at_or_above_v_o_is_rejected() -> None:
    bad = dataclasses.replace(PARAMS, v_crit=PARAMS.v_o)
    with pytest.raises(ConfigError, match="v_crit"):
        plan_for(bad, 1800, 500)


def test_weights_shift_the_optimum() -> None:
    """Weighting ramp delay heavily must not raise the ramp delay per cycle of the optimum."""
    base = plan_for(PARAMS, 1800, 400)
    ramp_heavy = plan_for(dataclasses.replace(PARAMS, w_r=5.0), 1800, 400)
    assert ramp_heavy.feasible
    assert ramp_heavy.sum_ramp_delay_veh_s / ramp_heavy.n <= base.sum_ramp_delay_veh_s / base.n + 1e-9
