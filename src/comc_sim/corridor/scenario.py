"""Simulation scenarios: corridor, vehicles, demand, run and SUMO settings, loaded from TOML.

A scenario file may say ``extends = "defaults.toml"`` (a path relative to itself); its tables are
merged key by key over the parent's. ``[planner]`` and ``[vehicle]`` are the planner's own tables
(:mod:`comc_sim.planner.inputs`), so a controller builds its plan from the same file.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from comc_sim.config import ConfigError, from_mapping, path_or_builtin, read_toml
from comc_sim.corridor.adaptive_spec import AdaptiveSpec
from comc_sim.corridor.behaviour import DEFAULT_BEHAVIOUR, Behaviour, load_behaviour
from comc_sim.corridor.controller_specs import AlineaSpec, FifoOptimalSpec, VirtualPlatoonSpec
from comc_sim.corridor.demand_spec import MAX_LANE_VPH, DemandSpec, check_lane_shares
from comc_sim.corridor.drivers import HdvSpec, LaneChangeSpec, W99Spec
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.corridor.run_spec import RunSpec, SumoSpec
from comc_sim.planner.inputs import PlannerParams, PlannerSpec, VehicleSpec, builtin_scenario_dir, mps_to_kmh

TABLES = (
    "planner", "vehicle", "w99", "hdv", "lane_change", "network", "control", "comc", "alinea", "demand",
    "run", "sumo", "adaptive", "fifo_optimal", "virtual_platoon",
)  # fmt: skip
"""Tables a scenario file may hold (besides the top-level ``extends`` and ``name``)."""

Override = tuple[str, Any]
"""A scenario key set over its file: ``("demand.cav_share", 0.4)``."""


def value_text(value: Any) -> str:
    """A scenario value as a run key or a message writes it: TOML's true/false, numbers in short form."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


@dataclass(frozen=True)
class ControlSpec:
    """Limits a controller may use on the corridor (checked against the ramp length on load)."""

    max_hold_distance_m: float = field(default=200.0, metadata={"range": (0.0, 5000.0), "unit": "m"})
    """Largest distance upstream of MP at which a ramp vehicle may be held (the planner's S)."""


SHOCKWAVE_GAP_POLICIES = ("strict", "paper", "off")
"""Run-time readings of constraint b (``[comc] shockwave_gap``), docs/controller.md."""


RAMP_WAIT_LIMIT_S = 240.0
"""The longest wait a road operator accepts per ramp vehicle (s): MnDOT meters its ramps so that "wait
times are no longer than four minutes per vehicle on local ramps" (two on freeway-to-freeway ramps),
the policy it adopted after the Twin Cities ramp-meter shut-down study of 2000-2001. Held against each
ramp vehicle's delay, which holds its wait to enter, at the hold and in the merge (docs/mixed-traffic.md)."""


@dataclass(frozen=True)
class CoMCSpec:
    """How the CoMC controller executes its plan: the choices the paper leaves open."""

    variant: str = "tabulated"
    """Reading of the planner's gap constraint a: "tabulated" or "printed"."""
    acceptance_probability: float = field(default=1.0, metadata={"range": (0.0, 1.0)})
    """Probability that an appointed mainline vehicle accepts; a refusal passes the request on."""
    facilitator_decel_mps2: float = field(
        default=1.0, metadata={"range": (0.0, 10.0), "open": "lo", "unit": "m/s^2"}
    )
    """Deceleration of F to v_C, ending at SC (the model treats the speed change as a step)."""
    shockwave_gap: str = "paper"
    """Constraint b at run time (:data:`SHOCKWAVE_GAP_POLICIES`): "strict", every cooperation begins
    at least T_sw after the previous one; "paper", cycles are T_sw apart on average (the plan's
    I = n / lambda >= T_sw), a short one allowed after a long one; "off", the count alone triggers."""
    enforce_shockwave_gap: bool | None = None
    """Old name, kept so older scenario files still run: true is ``shockwave_gap = "strict"``, false
    is "off"; given, it wins over ``shockwave_gap`` (which ``defaults.toml`` always sets)."""
    hold_formed_queue: bool = True
    """Once n stand, the queue is not moved up to WP: the platoon is released from where it stands
    when its leader can still make its planned arrival (:func:`release.reach_m`). Moving up, W99
    creeps to the new stops for 10-20 s, during which nobody counts as waiting."""
    anticipate: bool = True
    """Appoint F ahead of the platoon's completion, from the predicted standing times of the ramp
    vehicles and the predicted SC passages of the mainline vehicles (docs/controller.md)."""
    queue_period_s: float = field(default=0.5, metadata={"range": (0.0, 10.0), "open": "lo", "unit": "s"})
    """Period of the queue tasks (retrying refused holds, counting, appointing)."""
    extra_members: int = field(default=10, metadata={"range": (0, 60), "unit": "veh"})
    """Members beyond the plan's n a created gap may take when more vehicles wait and the gap at MP
    has room for them (0: always exactly n, as in the paper). With constraint b binding, n per
    cycle serves the queue at most at its arrival rate (docs/controller.md)."""
    service_margin: float = field(default=0.0, metadata={"range": (0.0, 1.0)})
    """``comc-oracle``: the fixed plan is made for (1 + this) times the ramp demand, or for the largest
    smaller margin (in steps of 0.01) that has a feasible plan, so that its cycles can serve more than
    arrives and make up cycles lost (:mod:`comc_sim.planner.margin`). 0: the plan for the demand itself,
    the paper's, whose cycles serve exactly the arrival rate (docs/controller.md)."""
    late_merge_gap: bool = False
    """A cycle that meets members of an earlier one still waiting on the acceleration lane to merge late
    makes its gap for them: F slows and holds v_C to EM as planned, and no platoon is released.
    False: the cycle is called off and F drives on (a platoon would meet the late mergers, or they
    would take its gap from standstill ahead of it). Near capacity the late mergers find no gap of
    their own, and the call-offs follow one another (docs/controller.md)."""
    courtesy: bool = True
    """More than one lane: the plan may ask merge-lane CAVs to move one lane left upstream of SC
    (courtesy changes, docs/multilane.md); false plans for the merge lane's flow as it comes."""
    courtesy_zone_m: float = field(default=400.0, metadata={"range": (50.0, 2000.0), "unit": "m"})
    """More than one lane: length of the zone in which courtesy changes are asked for."""
    courtesy_zone_lead_m: float = field(default=200.0, metadata={"range": (0.0, 2000.0), "unit": "m"})
    """More than one lane: the zone ends this far upstream of the point where F must begin to brake."""
    plan_lane_shares: tuple[float, ...] = ()
    """More than one lane: each lane's share of the mainline flow the plan is made for, merge lane
    first; empty: the demand's ``main_lane_shares`` (the lanes' flows where they enter)."""
    min_cav_share: float = field(default=1.0, metadata={"range": (0.0, 1.0)})
    """The lowest ``[demand] cav_share`` CoMC runs at; below it the controller runs as the base case
    and says so. With human drivers the self-driving part of each platoon jams the acceleration lane
    and cycles are called off: at 80-95 % CAVs the ramp waits 530-870 s on average, beyond the
    operator's 240 s limit (docs/mixed-traffic.md). 0 runs CoMC at any share."""

    def validate(self) -> None:
        """Known variants and constraint-b policies only; lane shares in [0, 1] adding up to 1."""
        check_lane_shares("plan_lane_shares", self.plan_lane_shares)
        if self.variant not in ("tabulated", "printed"):
            raise ConfigError(f"variant = {self.variant!r}; allowed tabulated, printed")
        if self.shockwave_gap not in SHOCKWAVE_GAP_POLICIES:
            raise ConfigError(
                f"shockwave_gap = {self.shockwave_gap!r}; allowed {', '.join(SHOCKWAVE_GAP_POLICIES)}"
            )

    @property
    def shockwave_policy(self) -> str:
        """The constraint-b policy in force (the old boolean key, if given, mapped onto it)."""
        if self.enforce_shockwave_gap is None:
            return self.shockwave_gap
        return "strict" if self.enforce_shockwave_gap else "off"


@dataclass(frozen=True)
class RunScenario:
    """Everything a simulation run needs besides the seed and the controller."""

    name: str
    source: str
    """File the scenario was read from (or "<code>")."""
    planner: PlannerSpec
    vehicle: VehicleSpec
    w99: W99Spec
    hdv: HdvSpec
    lane_change: LaneChangeSpec
    network: CorridorGeometry
    control: ControlSpec
    comc: CoMCSpec
    alinea: AlineaSpec
    demand: DemandSpec
    run: RunSpec
    sumo: SumoSpec
    behaviour: str = "sumo-default"
    """Driver-behaviour profile applied over [lane_change] and [w99] (comc_sim.corridor.behaviour)."""
    adaptive: AdaptiveSpec = field(default_factory=AdaptiveSpec)
    """The adaptive CoMC controller's estimator, re-planning and activation rule (docs/adaptive.md)."""
    fifo_optimal: FifoOptimalSpec = field(default_factory=FifoOptimalSpec)
    """The per-vehicle strategy ``fifo-optimal`` (docs/strategies.md)."""
    virtual_platoon: VirtualPlatoonSpec = field(default_factory=VirtualPlatoonSpec)
    """The per-vehicle strategy ``virtual-platoon`` (docs/strategies.md)."""
    overrides: tuple[Override, ...] = ()
    """Keys set over the file and its profile (``--set``, a batch's ``[set]`` and axes), in order."""

    def planner_params(self) -> PlannerParams:
        """The planner's SI parameters from this scenario's ``[planner]`` and ``[vehicle]`` tables.

        With ``[planner] ramp_storage`` the plan keeps its queue on the scenario's ramp (constraint f).
        """
        ramp_m = self.network.ramp_m if self.planner.ramp_storage else None
        return PlannerParams.from_specs(self.planner, self.vehicle, ramp_m)

    def with_duration(self, duration_s: float) -> RunScenario:
        """A copy with another horizon."""
        return dataclasses.replace(self, run=dataclasses.replace(self.run, duration_s=duration_s))

    def with_cav_share(self, share: float) -> RunScenario:
        """A copy with another CAV share (both streams)."""
        return dataclasses.replace(self, demand=dataclasses.replace(self.demand, cav_share=share))

    def with_demand(self, main_vph: float, ramp_vph: float) -> RunScenario:
        """A copy with other flows."""
        return dataclasses.replace(
            self, demand=dataclasses.replace(self.demand, main_vph=main_vph, ramp_vph=ramp_vph)
        )

    def resolved(self) -> dict[str, Any]:
        """The fully resolved configuration, as plain data (written next to every run)."""
        return dataclasses.asdict(self)


def braking_distance_m(planner: PlannerSpec) -> float:
    """Distance (m) to stop from the ramp speed v_r at the braking rate b."""
    v_r = planner.v_r_kmh / 3.6
    return v_r**2 / (2.0 * planner.b_mps2)


def check_ramp(planner: PlannerSpec, network: CorridorGeometry, control: ControlSpec, where: str) -> None:
    """The ramp must hold the braking distance from v_r plus the farthest waiting position."""
    need_m = braking_distance_m(planner) + control.max_hold_distance_m
    if network.ramp_m < need_m:
        raise ConfigError(
            f"{where} [network] ramp_m = {network.ramp_m:g} m is too short; "
            f"allowed ramp_m >= {need_m:.1f} m: "
            f"braking from v_r = {planner.v_r_kmh:g} km/h at b = {planner.b_mps2:g} m/s^2 takes "
            f"{braking_distance_m(planner):.1f} m, plus [control] max_hold_distance_m = "
            f"{control.max_hold_distance_m:g} m"
        )


def check_cross_sections(network: CorridorGeometry, run: RunSpec, where: str) -> None:
    """Cross-sections must lie on the mainline."""
    main_length_m = network.upstream_m + network.acc_lane_m + network.downstream_m
    if run.cross_section_to_m > main_length_m:
        raise ConfigError(
            f"{where} [run] cross_section_to_m = {run.cross_section_to_m:g} m lies beyond the mainline; "
            f"allowed [0, {main_length_m:g}] m"
        )


def check_border(network: CorridorGeometry, run: RunSpec, where: str) -> None:
    """The measured section's ends must lie on the first and last edges of both trips."""
    shortest_m = min(network.upstream_m, network.ramp_m, network.downstream_m)
    if run.border_m >= shortest_m:
        raise ConfigError(
            f"{where} [run] border_m = {run.border_m:g} m; allowed [0, {shortest_m:g}) m "
            "(shorter than the upstream, ramp and downstream edges)"
        )


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Tables of ``over`` merged key by key over those of ``base``."""
    merged = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


def _read_chain(path: Path, seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """A scenario file with its ``extends`` chain merged in (parent first)."""
    path = path.resolve()
    if path in seen:
        raise ConfigError(f"{path}: extends loop through {', '.join(str(p) for p in seen)}")
    data = read_toml(path)
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ConfigError(f"{path}: extends: expected a relative path string, got {parent!r}")
    return _merge(_read_chain(path.parent / parent, (*seen, path)), data)


def builtin_scenario_names() -> list[str]:
    """Names of the built-in simulation scenarios: the shipped files whose chain holds a ``[demand]``.

    Shared settings (``defaults.toml``, ``multilane.toml``), ``paper.toml`` and ``paper-results.toml``
    are not scenarios.
    """
    names = []
    for path in sorted(builtin_scenario_dir().glob("*.toml")):
        try:
            data = read_toml(path)
            if "extends" in data:
                data = _read_chain(path)
        except ConfigError:
            continue
        if "demand" in data:
            names.append(path.stem)
    return names


def resolve_path(name_or_path: str) -> Path:
    """A TOML path, or a built-in scenario name such as ``2C``."""
    found = path_or_builtin(name_or_path, builtin_scenario_dir())
    if found is not None:
        return found
    names = builtin_scenario_names()
    raise ConfigError(
        f"{name_or_path}: no such file and no built-in scenario of that name; built-in: {', '.join(names)}"
    )


def check_override_key(key: object, where: str) -> str:
    """A ``section.key`` of a scenario file (its table must exist; the key is checked on load)."""
    if not isinstance(key, str):
        raise ConfigError(f'{where}: {key!r}: expected a "section.key" string')
    table, dot, name = key.partition(".")
    if not dot or not name or "." in name:
        raise ConfigError(f"{where}: {key!r}: expected section.key, e.g. demand.cav_share")
    if table not in TABLES:
        raise ConfigError(f"{where}: {key!r}: unknown table {table!r}; allowed: {', '.join(TABLES)}")
    return key


def parse_override(text: str, where: str = "--set") -> Override:
    """``section.key=value`` as typed on a command line; the value is read as TOML, else as a word."""
    key, eq, raw = text.partition("=")
    if not eq or not raw.strip():
        raise ConfigError(f"{where} {text!r}: expected section.key=value, e.g. {where} demand.cav_share=0.4")
    key = check_override_key(key.strip(), where)
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()  # a bare word, such as off
    return key, value


def _apply_overrides(data: dict[str, Any], overrides: Sequence[Override], where: str) -> None:
    """Set each ``section.key`` of ``overrides`` in the merged scenario tables (last one wins)."""
    for key, value in overrides:
        table, _, name = check_override_key(key, where).partition(".")
        if not isinstance(data.get(table, {}), dict):
            raise ConfigError(f"{where}: {table}: expected a table")
        data[table] = {**data.get(table, {}), name: value}


def load_scenario(
    name_or_path: str | Path,
    behaviour: str | None = None,
    overrides: Sequence[Override] = (),
    name: str | None = None,
) -> RunScenario:
    """Load and validate a simulation scenario (path or built-in name).

    ``behaviour`` (a profile name or path) replaces the scenario's own ``behaviour`` key;
    ``overrides`` (``("demand.cav_share", 0.4)``, ...) then set keys over the file and the profile,
    each validated as the file's own key would be; ``name`` replaces the scenario's name.
    """
    path = resolve_path(str(name_or_path))
    data = _read_chain(path)
    where = str(path)
    profile = _behaviour_profile(data.pop("behaviour", None), behaviour, path, where)
    for table, values in (("lane_change", profile.lane_change), ("w99", profile.w99)):
        if values and isinstance(data.get(table, {}), dict):
            data[table] = {**data.get(table, {}), **values}
    if overrides:
        where = f"{path} with {', '.join(f'{k}={value_text(v)}' for k, v in overrides)}"
        _apply_overrides(data, overrides, where)
    own_name = data.pop("name", path.stem)
    if not isinstance(own_name, str):
        raise ConfigError(f"{where}: name: expected a string, got {own_name!r}")
    name = name or own_name
    unknown = sorted(set(data) - set(TABLES))
    if unknown:
        raise ConfigError(f"{where}: unknown table {unknown[0]!r}; allowed: {', '.join(TABLES)}")
    for table in TABLES:
        if not isinstance(data.get(table, {}), dict):
            raise ConfigError(f"{where}: {table}: expected a table")
    if "demand" not in data:
        raise ConfigError(f"{where} [demand]: missing (main_vph and ramp_vph are required)")
    planner = from_mapping(PlannerSpec, data.get("planner", {}), f"{where} [planner]")
    network = from_mapping(CorridorGeometry, data.get("network", {}), f"{where} [network]")
    control = from_mapping(ControlSpec, data.get("control", {}), f"{where} [control]")
    run = from_mapping(RunSpec, data.get("run", {}), f"{where} [run]")
    check_ramp(planner, network, control, where)
    check_cross_sections(network, run, where)
    check_border(network, run, where)
    demand = from_mapping(DemandSpec, data["demand"], f"{where} [demand]")
    if demand.main_vph > MAX_LANE_VPH * network.main_lanes:
        raise ConfigError(
            f"{where} [demand].main_vph: {demand.main_vph:g} is out of range for [network] main_lanes = "
            f"{network.main_lanes}; allowed [0, {MAX_LANE_VPH * network.main_lanes:g}] veh/h"
        )
    if demand.main_lane_shares and len(demand.main_lane_shares) != network.main_lanes:
        raise ConfigError(
            f"{where} [demand] main_lane_shares: {len(demand.main_lane_shares)} shares for "
            f"[network] main_lanes = {network.main_lanes}; allowed: one share per lane"
        )
    comc = from_mapping(CoMCSpec, data.get("comc", {}), f"{where} [comc]")
    if comc.plan_lane_shares and len(comc.plan_lane_shares) != network.main_lanes:
        raise ConfigError(
            f"{where} [comc] plan_lane_shares: {len(comc.plan_lane_shares)} shares for "
            f"[network] main_lanes = {network.main_lanes}; allowed: one share per lane"
        )
    scenario = RunScenario(
        name=name,
        source=str(path),
        overrides=tuple(overrides),
        planner=planner,
        vehicle=from_mapping(VehicleSpec, data.get("vehicle", {}), f"{where} [vehicle]"),
        w99=from_mapping(W99Spec, data.get("w99", {}), f"{where} [w99]"),
        hdv=from_mapping(HdvSpec, data.get("hdv", {}), f"{where} [hdv]"),
        lane_change=from_mapping(LaneChangeSpec, data.get("lane_change", {}), f"{where} [lane_change]"),
        network=network,
        control=control,
        comc=comc,
        alinea=from_mapping(AlineaSpec, data.get("alinea", {}), f"{where} [alinea]"),
        demand=demand,
        run=run,
        sumo=from_mapping(SumoSpec, data.get("sumo", {}), f"{where} [sumo]"),
        behaviour=profile.name,
        adaptive=from_mapping(AdaptiveSpec, data.get("adaptive", {}), f"{where} [adaptive]"),
        fifo_optimal=from_mapping(FifoOptimalSpec, data.get("fifo_optimal", {}), f"{where} [fifo_optimal]"),
        virtual_platoon=from_mapping(
            VirtualPlatoonSpec, data.get("virtual_platoon", {}), f"{where} [virtual_platoon]"
        ),
    )
    if abs(mps_to_kmh(network.main_speed_mps) - planner.v_o_kmh) > 1e-9:
        raise ConfigError(
            f"{where} [network] main_speed_kmh = {network.main_speed_kmh:g} differs from "
            f"[planner] v_o_kmh = {planner.v_o_kmh:g}; the plan assumes the design speed"
        )
    return scenario


def _behaviour_profile(own: object, chosen: str | None, path: Path, where: str) -> Behaviour:
    """The run's profile: ``chosen``, else the scenario's ``behaviour`` key, else the default."""
    if own is not None and not isinstance(own, str):
        raise ConfigError(f"{where}: behaviour: expected a profile name or a .toml path, got {own!r}")
    if chosen is not None:
        return load_behaviour(chosen)
    if own is None:
        return load_behaviour(DEFAULT_BEHAVIOUR)
    relative = path.parent / own if own.endswith(".toml") else own
    try:
        return load_behaviour(str(relative))
    except ConfigError as err:
        raise ConfigError(f"{where}: behaviour: {err}") from err
