"""The service margin: comc-oracle's plan for more ramp demand than arrives, as much more as is feasible."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from comc_sim.config import ConfigError
from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.comc import CoMCController
from comc_sim.corridor.scenario import load_scenario
from comc_sim.planner.margin import MARGIN_STEP, with_service_margin
from comc_sim.planner.model import plan_for
from comc_sim.planner.plan import Plan

PARAMS = load_scenario("2C").planner_params()
"""Table III on the built-in corridor: with its 700 m ramp, so constraint f bounds the plans."""


def plan_at(main_vph: float) -> Callable[[float], Plan]:
    return lambda ramp_vph: plan_for(PARAMS, main_vph, ramp_vph)


def test_no_margin_is_the_plan_for_the_demand_itself() -> None:
    plan, margin = with_service_margin(plan_at(1800.0), 500.0, 0.0)
    assert margin == 0.0 and plan == plan_for(PARAMS, 1800.0, 500.0)


def test_a_feasible_margin_plans_for_that_much_more_demand() -> None:
    plan, margin = with_service_margin(plan_at(2200.0), 300.0, 0.1)
    assert margin == 0.1 and plan.ramp_vph == pytest.approx(330.0)
    assert plan == plan_for(PARAMS, 2200.0, 330.0)
    nominal = plan_for(PARAMS, 2200.0, 300.0)
    assert plan.n / (330.0 / 3600.0) == pytest.approx(plan.cycle_s, rel=1e-9)  # eq. 21 at 330
    assert plan.n / (300.0 / 3600.0) > 1.05 * plan.t_sw_s  # n gather at 300 in more than T_sw: spare time
    assert nominal.n / (300.0 / 3600.0) == pytest.approx(nominal.t_sw_s, rel=1e-6)  # b binds: no spare time


def test_an_infeasible_margin_falls_back_to_the_largest_feasible_one() -> None:
    assert not plan_for(PARAMS, 2200.0, 440.0).feasible  # 10 % more than 400 has no plan
    plan, margin = with_service_margin(plan_at(2200.0), 400.0, 0.1)
    assert plan.feasible and 0.0 < margin < 0.1
    assert plan.ramp_vph == pytest.approx(400.0 * (1 + margin))
    larger = plan_for(PARAMS, 2200.0, 400.0 * (1 + margin + MARGIN_STEP))
    assert not larger.feasible  # the next step up has none


def test_no_feasible_margin_leaves_the_plan_for_the_demand() -> None:
    plan, margin = with_service_margin(plan_at(2400.0), 400.0, 0.2)  # no plan at 2400 + 400 at all
    assert margin == 0.0 and not plan.feasible and plan.ramp_vph == 400.0


def test_the_oracle_is_built_with_the_margin_and_reports_it() -> None:
    margined = load_scenario("2C", overrides=[("demand.main_vph", 2200.0), ("demand.ramp_vph", 300.0),
                                              ("comc.service_margin", 0.1)])  # fmt: skip
    controller = CONTROLLERS["comc-oracle"](margined, 1)
    assert isinstance(controller, CoMCController)
    assert controller.plan == plan_for(margined.planner_params(), 2200.0, 330.0)
    assert controller.summary()["service_margin"] == 0.1
    paper = CONTROLLERS["comc-oracle"](load_scenario("2C"), 1)
    assert isinstance(paper, CoMCController) and paper.summary()["service_margin"] == 0.0


def test_the_margin_is_refused_for_the_adaptive_controller_and_out_of_range() -> None:
    with pytest.raises(ConfigError, match="service_margin"):
        CONTROLLERS["comc"](load_scenario("2C", overrides=[("comc.service_margin", 0.1)]), 1)
    with pytest.raises(ConfigError, match="service_margin"):
        load_scenario("2C", overrides=[("comc.service_margin", 1.5)])
