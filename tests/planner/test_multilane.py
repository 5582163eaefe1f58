"""Theory tier: the multi-lane planner (courtesy lane changes) against one lane and a brute force."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from comc_sim.config import ConfigError
from comc_sim.planner import multilane
from comc_sim.planner.bruteforce import plan_lanes_bruteforce
from comc_sim.planner.inputs import Table4Row, load_paper
from comc_sim.planner.model import Model, plan_for
from comc_sim.planner.multilane import (
    MERGE_LANE_FLOOR_VPH,
    CourtesySpec,
    LanePlan,
    plan_lanes,
    split_flow,
)
from comc_sim.planner.plan import Plan, Variant

PAPER = load_paper()
PARAMS = PAPER.params

V_O = 120 / 3.6
CAPACITY_VPH = 3600 * V_O / (1.5 + 4.37 + 0.9 * V_O)
"""Eq. (26) at v_O = 120 km/h by hand: 33.33 / 35.87 m = 3345.4 veh/h."""

HEADWAY_S = (1.5 + 4.37 + 0.9 * V_O) / V_O
"""One minimum headway at v_O by hand: 35.87 m / 33.33 m/s = 1.0761 s."""


@pytest.mark.parametrize("row", PAPER.table4, ids=lambda r: r.name)
def test_one_lane_is_the_single_lane_plan(row: Table4Row) -> None:
    today = plan_for(PARAMS, row.demand.main_vph, row.demand.ramp_vph)
    lanes = plan_lanes(PARAMS, [row.demand.main_vph], row.demand.ramp_vph)
    assert lanes.merge == today
    assert lanes.courtesy_vph == 0 and lanes.courtesy_bound_vph == 0
    assert lanes.delay_veh_s_per_h == today.delay_veh_s_per_h
    assert lanes.lane_flows_after_vph == (row.demand.main_vph,)


# (lane flows veh/h, ramp veh/h, courtesy, variant, what the case shows), found by computing:
AGREEMENT_CASES = [
    ((1600, 1600), 300, CourtesySpec(), "tabulated", "capped by lane 1"),
    ((2000, 2200), 500, CourtesySpec(), "tabulated", "capped by lane 1 at 209 veh/h"),
    ((1800, 1800), 700, CourtesySpec(), "tabulated", "infeasible on one lane, feasible with courtesy"),
    ((1000, 1000), 300, CourtesySpec(), "tabulated", "interior optimum, c = 574 of 999 veh/h"),
    ((1000, 1000), 500, CourtesySpec(), "tabulated", "capped by one F per cycle: 83 veh/h stay on lane 0"),
    ((1600, 1600), 500, CourtesySpec(cost_s=12.0), "tabulated", "interior optimum, c = 549 of 809"),
    ((1700, 1900, 1500), 650, CourtesySpec(), "tabulated", "three lanes"),
    ((1800, 1800), 500, CourtesySpec(), "printed", "the printed gap constraint"),
    ((2400, 2400), 700, CourtesySpec(), "tabulated", "infeasible even with courtesy"),
    ((1777, 1376), 800, CourtesySpec(cost_s=16.3), "tabulated", "optimum just past a drop of n"),
]

COURTESY_TOL_VPH = 8.0
"""The brute force's c grid is 2 veh/h and D is flat near an interior optimum (0.01 % over 8 veh/h)."""


@pytest.mark.parametrize(
    ("flows", "ramp", "courtesy", "variant", "_why"), AGREEMENT_CASES, ids=[c[-1] for c in AGREEMENT_CASES]
)
def test_fast_search_agrees_with_the_brute_force(
    flows: tuple[float, ...], ramp: float, courtesy: CourtesySpec, variant: Variant, _why: str
) -> None:
    fast = plan_lanes(PARAMS, flows, ramp, variant, courtesy)
    brute = plan_lanes_bruteforce(PARAMS, flows, ramp, variant, courtesy)
    assert fast.feasible == brute.feasible
    if not fast.feasible:
        assert "no courtesy flow up to c_max" in fast.reason
        return
    assert fast.merge.n == brute.merge.n
    assert fast.delay_veh_s_per_h == pytest.approx(brute.delay_veh_s_per_h, rel=1e-3)
    # the brute force's merge plan comes from the feasible side of its speed grid, never below the
    # breakpoint solver at the same c; so the fast search, if it finds the best c to its 0.1 veh/h,
    # is not above the brute force by more than D's change over 0.1 veh/h (~1e-6 of D)
    assert fast.delay_veh_s_per_h <= brute.delay_veh_s_per_h * (1 + 1e-5)
    assert fast.courtesy_vph == pytest.approx(brute.courtesy_vph, abs=COURTESY_TOL_VPH)


def test_the_cases_show_what_they_claim() -> None:
    """The agreement cases cover a cap by lane 1, an interior optimum and a rescued infeasible demand."""
    capped = plan_lanes(PARAMS, (2000, 2200), 500)
    assert capped.bound_by == "lane 1 share of capacity"
    assert capped.courtesy_vph == pytest.approx(0.72 * CAPACITY_VPH - 2200, abs=1e-6)
    interior = plan_lanes(PARAMS, (1000, 1000), 300)
    assert 100 < interior.courtesy_vph < interior.courtesy_bound_vph - 100
    assert not plan_for(PARAMS, 1800, 700).feasible
    assert not plan_lanes(PARAMS, (1800, 1800), 700, courtesy=None).feasible
    rescued = plan_lanes(PARAMS, (1800, 1800), 700)
    assert rescued.feasible and rescued.merge.main_vph == pytest.approx(1800 - rescued.courtesy_vph)


def test_bound_by_hand() -> None:
    """c_max = min(q_0 - floor, 0.72 C - q_1), with C from eq. (26) worked out by hand."""
    assert plan_lanes(PARAMS, (1600, 1600), 400).courtesy_bound_vph == pytest.approx(
        0.72 * CAPACITY_VPH - 1600, rel=1e-12
    )
    assert plan_lanes(PARAMS, (900, 1000), 400).courtesy_bound_vph == pytest.approx(
        900 - MERGE_LANE_FLOOR_VPH, rel=1e-12
    )
    full = plan_lanes(PARAMS, (1600, 2500), 400)  # lane 1 already above 0.72 C
    assert full.courtesy_bound_vph == 0 and full.courtesy_vph == 0


@pytest.mark.parametrize("share", [0.5, 0.72, 0.9])
def test_courtesy_never_exceeds_its_bound(share: float) -> None:
    courtesy = CourtesySpec(lane_cap_share=share)
    for flows in [(1200, 1200), (1600, 1600), (1800, 1400), (2200, 2000), (1500, 1700, 1600, 1400)]:
        for ramp in (200, 400, 600):
            plan = plan_lanes(PARAMS, flows, ramp, courtesy=courtesy)
            c = plan.courtesy_vph
            assert 0 <= c <= plan.courtesy_bound_vph
            assert plan.courtesy_bound_vph <= max(0.0, share * CAPACITY_VPH - flows[1]) + 1e-9
            assert plan.courtesy_bound_vph <= flows[0] - MERGE_LANE_FLOOR_VPH
            if plan.feasible:
                after = plan.lane_flows_after_vph
                assert after[1] <= max(share * CAPACITY_VPH, flows[1]) + 1e-9
                assert sum(after) == pytest.approx(sum(flows), rel=1e-12)
                assert after[2:] == tuple(flows[2:])


def test_disabled_courtesy_is_the_single_lane_plan_of_lane_0() -> None:
    plan = plan_lanes(PARAMS, (1600, 1600), 400, courtesy=None)
    assert plan.courtesy_vph == 0 and plan.courtesy_bound_vph == 0 and plan.bound_by == "disabled"
    assert plan.merge == plan_for(PARAMS, 1600, 400)
    assert plan_lanes(PARAMS, (1600, 1600), 400).courtesy_vph > 0  # with courtesy, it is used here


def test_objective_adds_the_courtesy_delay() -> None:
    """D(c) = D_1(q_0 - c) + w_m c cost_s 3600, with c in veh/s; checked with w_m = 2."""
    params = dataclasses.replace(PARAMS, w_m=2.0)
    plan = plan_lanes(params, (1600, 1600), 400)
    assert plan.courtesy_cost_s == pytest.approx(HEADWAY_S, rel=1e-12)
    expected = 2.0 * plan.courtesy_vph * HEADWAY_S
    assert plan.courtesy_delay_veh_s_per_h == pytest.approx(expected, rel=1e-12)
    assert plan.delay_veh_s_per_h == pytest.approx(plan.merge.delay_veh_s_per_h + expected, rel=1e-12)
    merge_alone = plan_for(params, plan.merge.main_vph, 400)
    assert merge_alone.delay_veh_s_per_h == pytest.approx(plan.merge.delay_veh_s_per_h, rel=1e-9)


def test_a_dear_courtesy_change_is_not_used() -> None:
    """At 60 s per change, moving any vehicle costs more than CoMC saves on the merge lane."""
    plan = plan_lanes(PARAMS, (1600, 1600), 400, courtesy=CourtesySpec(cost_s=60.0))
    assert plan.courtesy_vph == 0
    assert plan.merge == plan_for(PARAMS, 1600, 400)


SOLVE_BUDGET = 17 + 2 * 11 + 20
"""Grid points, two bisections from one grid step (at most 2409/16 veh/h) to 0.1 veh/h, golden section."""


@pytest.mark.parametrize(("flows", "ramp", "cost_s"), [((1800, 1500), 450, None), ((1777, 1376), 800, 16.3)])
def test_the_search_stays_within_its_budget(
    monkeypatch: pytest.MonkeyPatch, flows: tuple[float, ...], ramp: float, cost_s: float | None
) -> None:
    """At most 59 single-lane solves of about 1 ms each keep one plan well under 100 ms."""
    calls = []
    real_solve = multilane.solve

    def counting_solve(model: Model) -> Plan:
        calls.append(model)
        return real_solve(model)

    monkeypatch.setattr(multilane, "solve", counting_solve)
    plan_lanes(PARAMS, flows, ramp, courtesy=CourtesySpec(cost_s=cost_s))
    assert 17 < len(calls) <= SOLVE_BUDGET


def test_an_optimum_just_past_a_drop_of_n_is_found() -> None:
    """The platoon size drops from 27 to 26 at c = 1010 veh/h; D is least just past it, not at c_max."""
    plan = plan_lanes(PARAMS, (1777, 1376), 800, courtesy=CourtesySpec(cost_s=16.3))
    assert plan.merge.n == 26
    assert 1008 < plan.courtesy_vph < 1014 < plan.courtesy_bound_vph


def test_json_is_strict_json() -> None:
    for plan in (plan_lanes(PARAMS, (1800, 1800), 500), plan_lanes(PARAMS, (2400, 2400), 700)):
        data = json.loads(json.dumps(plan.as_json(), allow_nan=False))
        assert data["n_lanes"] == 2 and data["feasible"] is plan.feasible
        assert data["merge_lane"]["feasible"] is plan.feasible
        assert ("delay_veh_s_per_h" in data) is plan.feasible


def test_split_flow() -> None:
    assert split_flow(3600, 2) == (1800, 1800)
    assert split_flow(3000, 3) == (1000, 1000, 1000)
    with pytest.raises(ConfigError, match="allowed 1-4"):
        split_flow(3000, 5)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"lane_cap_share": 0.0}, r"courtesy\.lane_cap_share: 0\.0 is out of range; allowed \(0\.0, 1\.0\]"),
        ({"lane_cap_share": 1.2}, r"courtesy\.lane_cap_share: 1\.2 is out of range; allowed \(0\.0, 1\.0\]"),
        ({"lane_cap_share": math.nan}, r"courtesy\.lane_cap_share: nan is not a finite number"),
        ({"cost_s": 0.0}, r"courtesy\.cost_s: 0\.0 is out of range; allowed \(0\.0, 60\.0\] s"),
        ({"cost_s": -1.0}, r"courtesy\.cost_s: -1\.0 is out of range"),
        ({"cost_s": 61.0}, r"courtesy\.cost_s: 61\.0 is out of range; allowed \(0\.0, 60\.0\] s"),
    ],
)
def test_bad_courtesy_spec_names_the_key_and_range(kwargs: dict[str, float], needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        CourtesySpec(**kwargs)


@pytest.mark.parametrize(
    ("flows", "needle"),
    [
        ((), "0 lanes; allowed 1-4"),
        ((1000,) * 5, "5 lanes; allowed 1-4"),
        ((0, 1000), r"lane 0 = 0 veh/h is out of range; allowed \(0, 3345\) veh/h"),
        ((1000, -1), r"lane 1 = -1 veh/h is out of range; allowed \[0, 3345\) veh/h"),
        ((1000, 3400), r"lane 1 = 3400 veh/h is out of range"),
        ((1000, 1000, math.inf), "lane 2 = inf veh/h is out of range"),
    ],
)
def test_bad_lane_flows_are_clear_errors(flows: tuple[float, ...], needle: str) -> None:
    with pytest.raises(ConfigError, match=f"lane flows: .*{needle}"):
        plan_lanes(PARAMS, flows, 400)


def test_infeasible_result_says_why() -> None:
    plan: LanePlan = plan_lanes(PARAMS, (2400, 2400), 700)
    assert not plan.feasible and math.isnan(plan.delay_veh_s_per_h)
    assert "c_max = 9 veh/h" in plan.reason and "lane 0 carries 2391 veh/h" in plan.reason
    assert plan.courtesy_vph == 0 and plan.lane_flows_after_vph == (2400, 2400)


def test_the_merge_lane_keeps_a_vehicle_for_every_cycle() -> None:
    plan = plan_lanes(PARAMS, (1000.0, 1000.0), 500.0)
    assert plan.feasible and plan.bound_by == "merge-lane flow"
    left_vph = plan.lane_flows_after_vph[0]
    assert left_vph >= plan.merge.cycles_per_hour  # one F per cycle
    assert left_vph < 0.1 * plan.courtesy_bound_vph  # the floor, not c_max, stops the courtesy
