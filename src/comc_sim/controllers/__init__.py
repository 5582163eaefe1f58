"""Upper-level controllers, looked up by name for ``comc run --controller NAME``.

A controller talks to the :class:`~comc_sim.controllers.base.Facade` protocol only: it never imports
libsumo, :mod:`comc_sim.sim` or anything above it. May import the config, :mod:`comc_sim.planner`
and :mod:`comc_sim.corridor`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from comc_sim.config import ConfigError
from comc_sim.controllers.base import NEVER_ACTS, BaseController, Controller, Facade, LaneChanges, Role
from comc_sim.controllers.names import ADAPTIVE_COMC, PAPER_COMC
from comc_sim.corridor.scenario import RunScenario
from comc_sim.planner.plan import Variant

if TYPE_CHECKING:
    from comc_sim.controllers.adaptive.off_mode import OffMode
    from comc_sim.controllers.adaptive.warm import Prior
    from comc_sim.planner.multilane import LanePlan

ControllerFactory = Callable[[RunScenario, int], Controller]
"""Builds a controller for a scenario and a run's seed."""


def _base(scenario: RunScenario, seed: int) -> Controller:
    """The do-nothing base case."""
    return BaseController()


def _variant(scenario: RunScenario) -> Variant:
    """The planner variant of ``[comc] variant``."""
    return "printed" if scenario.comc.variant == "printed" else "tabulated"


def lane_plan(scenario: RunScenario, courtesy: bool | None = None, ramp_vph: float | None = None) -> LanePlan:
    """The merge lane's plan of a multi-lane scenario for its nominal demand (:func:`plan_lanes`).

    The lane flows are the mainline's times ``[comc] plan_lane_shares`` (the demand's entry shares by
    default); courtesy changes as ``[comc] courtesy`` says, unless ``courtesy`` is given; the ramp's
    flow is the demand's unless ``ramp_vph`` is given.
    """
    from comc_sim.planner.multilane import DEFAULT_COURTESY, plan_lanes

    spec, demand = scenario.comc, scenario.demand
    shares = plan_lane_shares(scenario)
    flows = [demand.main_vph * share for share in shares]
    allowed = spec.courtesy if courtesy is None else courtesy
    courtesy_spec = DEFAULT_COURTESY if allowed else None
    ramp = demand.ramp_vph if ramp_vph is None else ramp_vph
    return plan_lanes(scenario.planner_params(), flows, ramp, _variant(scenario), courtesy_spec)


def _comc_oracle(scenario: RunScenario, seed: int) -> Controller:
    """CoMC with one fixed plan: the planner's optimum for the file's nominal demand (base if infeasible).

    The paper's controller, which knows the demand beforehand. On more than one lane the plan is
    the merge lane's (:func:`lane_plan`), with courtesy changes unless ``[comc] courtesy = false``.
    """
    from comc_sim.controllers.comc import CoMCController
    from comc_sim.controllers.comc.lanes import MultiLane
    from comc_sim.planner.margin import with_service_margin
    from comc_sim.planner.model import plan_for

    if scenario.demand.cav_share < scenario.comc.min_cav_share:
        return _below_min_share(scenario, seed)
    params = scenario.planner_params()
    spec, demand, lanes = scenario.comc, scenario.demand, scenario.network.main_lanes
    border_m = scenario.run.border_m
    if lanes == 1:
        variant = _variant(scenario)
        plan, margin = with_service_margin(
            lambda ramp: plan_for(params, demand.main_vph, ramp, variant),
            demand.ramp_vph,
            spec.service_margin,
        )
        return CoMCController(plan, params, seed, spec, border_m=border_m, service_margin=margin)
    planned, margin = with_service_margin(
        lambda ramp: lane_plan(scenario, ramp_vph=ramp), demand.ramp_vph, spec.service_margin
    )
    multi = MultiLane(lanes, planned.courtesy_vph if planned.feasible else 0.0)
    return CoMCController(
        planned.merge, params, seed, spec, border_m=border_m, lanes=multi, service_margin=margin
    )


def _comc(scenario: RunScenario, seed: int) -> Controller:
    """Adaptive CoMC: the plan from loop estimates, re-planned as demand changes (docs/adaptive.md)."""
    from comc_sim.controllers.adaptive import AdaptiveCoMCController
    from comc_sim.corridor.demand_profile import mean_flow_vph

    d = scenario.demand

    def demanded(t0: float, t1: float) -> tuple[float, float]:
        main = mean_flow_vph(d.main_profile, d.main_vph, t0, t1)
        return main, mean_flow_vph(d.ramp_profile, d.ramp_vph, t0, t1)

    if scenario.comc.service_margin:
        raise ConfigError(
            f"[comc] service_margin = {scenario.comc.service_margin}: it sets comc-oracle's fixed plan; the "
            "adaptive comc re-plans from its loops and hands the ramp over when its cycles fall behind "
            "([adaptive] service_backlog_platoons), so set service_margin = 0 for it"
        )
    off_mode = _off_mode(scenario, seed)  # refused in mixed traffic, as it would be while CoMC is off
    if d.cav_share < scenario.comc.min_cav_share:
        return _below_min_share(scenario, seed, ADAPTIVE_COMC)
    params, spec, lanes = scenario.planner_params(), scenario.adaptive, scenario.network.main_lanes
    return AdaptiveCoMCController(
        params, seed, scenario.comc, spec, _variant(scenario), scenario.run.border_m, demanded,
        main_lanes=lanes, upstream_m=scenario.network.upstream_m, off_mode=off_mode,
        prior=_prior(scenario, demanded) if spec.warm_start else None,
    )  # fmt: skip


def _prior(scenario: RunScenario, demanded: Callable[[float, float], tuple[float, float]]) -> Prior:
    """A warm start's demand: the scenario's over its first plan window, as a time-of-day table gives it."""
    from comc_sim.controllers.adaptive.warm import Prior

    shares = plan_lane_shares(scenario) if scenario.network.main_lanes > 1 else ()
    return Prior(*demanded(0.0, scenario.adaptive.plan_window_s), lane_shares=tuple(shares))


def plan_lane_shares(scenario: RunScenario) -> tuple[float, ...]:
    """The shares a multi-lane plan splits the mainline by: ``[comc] plan_lane_shares``, else the demand's."""
    return tuple(scenario.comc.plan_lane_shares or scenario.demand.lane_shares(scenario.network.main_lanes))


def _off_mode(scenario: RunScenario, seed: int) -> OffMode | None:
    """Adaptive CoMC's ``[adaptive] off_mode``: None for SUMO's own merging, else the strategy."""
    from comc_sim.controllers.adaptive.off_mode import OffMode
    from comc_sim.controllers.pervehicle.sequence import SequenceController

    name = scenario.adaptive.off_mode
    if name == "base":
        return None
    try:
        strategy = CONTROLLERS[name](scenario, seed)
    except ConfigError as err:
        raise ConfigError(f"[adaptive] off_mode = {name!r}: {err}; or off_mode = 'base'") from err
    assert isinstance(strategy, SequenceController)
    return OffMode(strategy)


def _alinea(scenario: RunScenario, seed: int) -> Controller:
    """ALINEA local ramp metering with the scenario's ``[alinea]`` settings (its queue storage checked)."""
    from comc_sim.controllers.alinea import AlineaController

    scenario.alinea.check_storage(scenario.network.ramp_m, scenario.source)
    # the slowest start from the stop line: a human driver's cc8 in mixed traffic, else the CAVs' a_max
    a_max = scenario.planner_params().a_max
    accel = min(a_max, scenario.hdv.cc8_mps2) if scenario.demand.cav_share < 1.0 else a_max
    return AlineaController(scenario.alinea, accel_mps2=accel, main_lanes=scenario.network.main_lanes)


PER_VEHICLE_NEEDS = "each vehicle of the merging sequence is steered by speed commands, which a CAV takes"
"""Why the per-vehicle strategies run only in a corridor of CAVs on one mainline lane."""


def check_per_vehicle(name: str, scenario: RunScenario) -> None:
    """A per-vehicle strategy needs every vehicle a CAV and one mainline lane (:data:`PER_VEHICLE_NEEDS`)."""
    share, lanes = scenario.demand.cav_share, scenario.network.main_lanes
    if share < 1.0:
        raise ConfigError(
            f"{scenario.source}: [demand] cav_share = {share:g}: controller {name!r} needs every vehicle "
            f"to be a CAV ({PER_VEHICLE_NEEDS}); allowed cav_share = 1"
        )
    if lanes > 1:
        raise ConfigError(
            f"{scenario.source}: [network] main_lanes = {lanes}: controller {name!r} drives a one-lane "
            "freeway only (its sequence is one lane's); allowed main_lanes = 1"
        )


def _fifo_optimal(scenario: RunScenario, seed: int) -> Controller:
    """Decentralised optimal merging (Rios-Torres & Malikopoulos 2017) with ``[fifo_optimal]``."""
    from comc_sim.controllers.pervehicle import FifoOptimalController

    check_per_vehicle("fifo-optimal", scenario)
    spec = scenario.fifo_optimal
    spec.check_corridor(scenario.network)
    return FifoOptimalController(spec, scenario.planner_params())


def _virtual_platoon(scenario: RunScenario, seed: int) -> Controller:
    """Virtual-vehicle mapping (Uno et al. 1999) with ``[virtual_platoon]``."""
    from comc_sim.controllers.pervehicle import VirtualPlatoonController

    check_per_vehicle("virtual-platoon", scenario)
    spec = scenario.virtual_platoon
    spec.check_corridor(scenario.network)
    return VirtualPlatoonController(spec, scenario.planner_params())


CAVS_ON_LANES = (
    "on more lanes its protected gap and courtesy changes suspend other vehicles' own lane changes, "
    "which only a CAV takes as a command"
)
"""Why the CoMC controllers drive more than one lane only in a corridor of CAVs."""


def _cavs_on_lanes(name: str, factory: ControllerFactory) -> ControllerFactory:
    """``factory``, refusing mixed traffic on more than one mainline lane (:data:`CAVS_ON_LANES`)."""

    def build(scenario: RunScenario, seed: int) -> Controller:
        lanes, share = scenario.network.main_lanes, scenario.demand.cav_share
        if lanes > 1 and share < 1.0:
            raise ConfigError(
                f"{scenario.source}: [demand] cav_share = {share:g} with [network] main_lanes = {lanes}: "
                f"controller {name!r} needs every vehicle to be a CAV there ({CAVS_ON_LANES}); "
                "allowed cav_share = 1"
            )
        return factory(scenario, seed)

    build.__doc__ = factory.__doc__
    return build


def _below_min_share(scenario: RunScenario, seed: int, name: str = PAPER_COMC) -> Controller:
    """CoMC that does nothing (the base case) and says why: the CAV share is below ``min_cav_share``."""
    from comc_sim.controllers.comc import CoMCController
    from comc_sim.corridor.scenario import RAMP_WAIT_LIMIT_S
    from comc_sim.planner.plan import Plan

    share, least, d = scenario.demand.cav_share, scenario.comc.min_cav_share, scenario.demand
    reason = (
        f"[demand] cav_share = {share:g} is below [comc] min_cav_share = {least:g}: with human drivers "
        f"CoMC cannot serve the ramp within the {RAMP_WAIT_LIMIT_S:g} s wait limit; it runs as the base case"
    )
    plan = Plan(False, reason, _variant(scenario), d.main_vph, d.ramp_vph)
    ctl = CoMCController(plan, scenario.planner_params(), seed, scenario.comc, border_m=scenario.run.border_m)
    ctl.inactive_reason, ctl.needs = reason, NEVER_ACTS  # SUMO runs alone, as for the base case
    ctl.reported_as = name
    return ctl


CONTROLLERS: dict[str, ControllerFactory] = {
    "base": _base,
    "comc": _cavs_on_lanes("comc", _comc),
    "comc-oracle": _cavs_on_lanes("comc-oracle", _comc_oracle),
    "alinea": _alinea,
    "fifo-optimal": _fifo_optimal,
    "virtual-platoon": _virtual_platoon,
}
"""Registered controllers by name."""

__all__ = [
    "CONTROLLERS",
    "BaseController",
    "Controller",
    "ControllerFactory",
    "Facade",
    "LaneChanges",
    "Role",
    "lane_plan",
]
