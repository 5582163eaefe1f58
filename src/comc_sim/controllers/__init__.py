"""Upper-level controllers, looked up by name for ``comc run --controller NAME``."""

from __future__ import annotations

from collections.abc import Callable

from comc_sim.controllers.base import BaseController, Controller, Facade, LaneChanges, Role
from comc_sim.run_scenario import RunScenario

ControllerFactory = Callable[[RunScenario, int], Controller]
"""Builds a controller for a scenario and a run's seed."""


def _base(scenario: RunScenario, seed: int) -> Controller:
    """The do-nothing base case."""
    return BaseController()


def _comc(scenario: RunScenario, seed: int) -> Controller:
    """CoMC with the planner's optimum for the scenario's demand (the base case if infeasible)."""
    from comc_sim.controllers.comc import CoMCController
    from comc_sim.planner import Variant, plan_for

    params = scenario.planner_params()
    variant: Variant = "printed" if scenario.comc.variant == "printed" else "tabulated"
    plan = plan_for(params, scenario.demand.main_vph, scenario.demand.ramp_vph, variant)
    return CoMCController(plan, params, seed, scenario.comc, border_m=scenario.run.border_m)


def _alinea(scenario: RunScenario, seed: int) -> Controller:
    """ALINEA local ramp metering with the scenario's ``[alinea]`` settings."""
    from comc_sim.controllers.alinea import AlineaController

    # the slowest start from the stop line: a human driver's cc8 in mixed traffic, else the CAVs' a_max
    a_max = scenario.planner_params().a_max
    accel = min(a_max, scenario.hdv.cc8_mps2) if scenario.demand.cav_share < 1.0 else a_max
    return AlineaController(scenario.alinea, accel_mps2=accel)


CONTROLLERS: dict[str, ControllerFactory] = {"base": _base, "comc": _comc, "alinea": _alinea}
"""Registered controllers by name."""

__all__ = [
    "CONTROLLERS",
    "BaseController",
    "Controller",
    "ControllerFactory",
    "Facade",
    "LaneChanges",
    "Role",
]
