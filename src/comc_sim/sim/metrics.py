"""Measurements of Section IV-B, as pure functions of a run's raw records.

- Travel time over the whole trip except its first and last ``border_m`` (100 m), from the
  front-bumper crossings of the two ends; ideal time = sum over links of length / design speed;
  delay = travel time - ideal. Means are over vehicles that completed the section.
- Insertion wait counts as delay (:data:`DELAY_BASIS`): a vehicle SUMO cannot insert because the
  queue reaches the network's upstream end waits outside the network, and that wait is part of its
  trip. ``travel_time_s`` / ``delay_s`` include it; ``section_travel_time_s`` / ``section_delay_s``
  are the measured section alone. Vehicles never inserted are in the backlog, not in the means.
- Throughput: vehicles crossing the end of the measured section per hour, counted from the time
  the first free-flowing mainline vehicle could reach it.
- Collisions: distinct (collider, victim) pairs in physical contact (see docs/testbed.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, TypedDict

import numpy as np
import pandas as pd

from comc_sim.corridor.network import CorridorGeometry
from comc_sim.corridor.scenario import RAMP_WAIT_LIMIT_S
from comc_sim.planner.inputs import SECONDS_PER_HOUR, mps_to_kmh
from comc_sim.sim.records import RunRecords
from comc_sim.sim.sumo_files import ENTRY, EXIT  # the measured section's detectors

DELAY_BASIS = "section + insertion wait"
"""What the headline travel times and delays hold (the tables and reports say it)."""

STREAMS = ("mainline", "ramp", "overall")
"""The streams a run's travel times and delays are reported for."""

TRAVEL_METRICS = tuple(f"{s}_{m}_s" for m in ("travel_time", "delay") for s in STREAMS)
"""Mean travel time and delay per stream (Tables V, VI)."""

HEADLINE_METRICS = (*TRAVEL_METRICS, "throughput_vph", "vehicles_completed", "insertion_backlog")
"""The headline figures of a run: the CLI's summary line, the report's tables and the regression
reference read these (with :data:`SAFETY_METRICS`)."""

ENERGY_METRICS = (
    *(f"{s}_fuel_l_per_100km" for s in STREAMS),
    *(f"{s}_co2_g_per_km" for s in STREAMS),
    "fuel_total_l",
    "co2_total_kg",
)
"""Fuel and CO2 of a run (:func:`energy`): per vehicle-km of each stream's completed trips, and in all."""

SERVICE_METRICS = ("ramp_delay_p95_s", "ramp_delay_max_s", "ramp_over_wait_limit")
"""The ramp's service (:func:`ramp_service`): every demanded ramp vehicle's delay, counted up to the
end for those that had not completed the section, against :data:`RAMP_WAIT_LIMIT_S`."""

SAFETY_METRICS = ("collisions", "teleports", "emergency_brakes")
"""Safety counts of a run, reported and pinned for every run."""

COMC_METRICS = (
    "cycles",
    "cycles_aborted",
    "requests_declined",
    "mean_platoon_size",
    "arrival_error_s",
    "merge_failures",
    "guard_interventions",
    "chain_interventions",
    "holds_refused",
    "ramp_queue_at_end",
    "humans_released",
    "self_driving_members",
)
"""The numeric figures the CoMC controller adds to ``summary.json`` (reported per scenario)."""


COST_KEYS = ("wall_s", "control_cpu_s", "sumo_cpu_s", "libsumo_calls")
"""Keys of a run's summary that measure what the run cost, not what it simulated: two runs of one
simulation differ in them (times), or on two backends (the plain binary makes no libsumo call,
TraCI's SUMO is another process with no ``sumo_cpu_s``)."""


def simulated(summary: Mapping[str, object]) -> dict[str, object]:
    """A run's summary without :data:`COST_KEYS`: what two runs of one simulation share."""
    return {k: v for k, v in summary.items() if k not in COST_KEYS}


class RunSummary(TypedDict, total=False):
    """``summary.json``: the run's measurements (:func:`summary`), the controller's keys, wall time."""

    scenario: str
    seed: int
    duration_s: float
    main_vph: float
    ramp_vph: float
    mainline_travel_time_s: float
    ramp_travel_time_s: float
    overall_travel_time_s: float
    mainline_delay_s: float
    ramp_delay_s: float
    overall_delay_s: float
    mainline_ideal_time_s: float
    ramp_ideal_time_s: float
    ramp_delay_p95_s: float
    ramp_delay_max_s: float
    ramp_over_wait_limit: int
    throughput_vph: float
    vehicles_demanded: int
    vehicles_demanded_main: int
    vehicles_demanded_ramp: int
    vehicles_inserted: int
    vehicles_completed: int
    vehicles_completed_main: int
    vehicles_completed_ramp: int
    insertion_backlog: int
    insertion_backlog_ramp: int
    mean_insertion_delay_s: float
    mean_insertion_delay_main_s: float
    mean_insertion_delay_ramp_s: float
    collisions: int
    collision_steps: int
    collisions_near_control: int
    teleports: int
    emergency_brakes: int
    mainline_fuel_l_per_100km: float
    ramp_fuel_l_per_100km: float
    overall_fuel_l_per_100km: float
    mainline_co2_g_per_km: float
    ramp_co2_g_per_km: float
    overall_co2_g_per_km: float
    fuel_total_l: float
    co2_total_kg: float
    emission_class: str
    running_at_end: int
    seed_sumo: int
    sumo_version: str
    sumo_warnings: dict[str, int]
    wall_s: float
    control_cpu_s: float
    sumo_cpu_s: float
    libsumo_calls: int
    cav_share: float
    realised_cav_share: float
    controller: str
    comc_active: bool
    comc_inactive_reason: str
    plan: dict[str, object]
    cycles: int
    cycles_aborted: int
    requests_declined: int
    mean_platoon_size: float
    arrival_error_s: float
    merge_failures: int
    guard_interventions: int
    chain_interventions: int
    holds_refused: int
    ramp_queue_at_end: int
    delay_basis: str
    mainline_section_delay_s: float
    ramp_section_delay_s: float
    overall_section_delay_s: float
    mainline_section_travel_time_s: float
    behaviour: str
    shockwave_gap: str
    anticipated_cycles: int
    anticipation_fallbacks: int
    anticipation_short: int
    late_merge_call_offs: int
    late_merge_gaps: int
    service_margin: float
    vehicles_lost: int
    queue_overflow: int
    max_merge_x_m: float
    ramp_delay_split_vehicles: int
    ramp_delay_approach_s: float
    ramp_delay_formation_s: float
    ramp_delay_wait_f_s: float
    ramp_delay_release_s: float
    ramp_delay_merge_s: float
    ramp_delay_downstream_s: float
    ramp_delay_parts_sum_s: float
    model_ramp_delay_approach_s: float
    model_ramp_delay_formation_s: float
    model_ramp_delay_wait_f_s: float
    model_ramp_delay_release_s: float
    model_ramp_delay_merge_s: float
    model_ramp_delay_downstream_s: float
    model_ramp_delay_s: float
    humans_released: int
    self_driving_members: int
    meter_cycles: int
    mean_occupancy_pct: float
    target_occupancy_pct: float
    mean_rate_vph: float
    override_cycles: int
    longest_queue_m: float
    comc_main_lanes: int
    courtesy_planned_vph: float
    courtesy_off_reason: str
    courtesy_zone_from_m: float
    courtesy_zone_to_m: float
    courtesy_asked: int
    courtesy_moved: int
    courtesy_failed: int
    sequenced: int
    sequence_late_merges: int
    sequence_merged: int
    sequence_retimed: int
    sequence_unfit: int
    projection_steps: int
    mapping_swaps: int
    creep_stops: int
    room_steps: int
    stranded_rooms: int
    approach_stops: int
    off_mode: str
    off_mode_waits: int
    courtesy_moved_vph: float
    gap_held_vehicles: int
    discipline_from_m: float
    discipline_held: int
    gap_intrusions: int
    gap_intruders: str


def section_ideal_s(geometry: CorridorGeometry, stream: str, border_m: float) -> float:
    """Free-flow time over the measured section of ``stream``."""
    return geometry.ideal_time_s(stream, border_m, geometry.trip_length_m(stream) - border_m)


def vehicle_table(rec: RunRecords) -> pd.DataFrame:
    """One row per demanded vehicle: insertion, section entry/exit, travel time, ideal, delay."""
    geometry = rec.scenario.network
    border = rec.scenario.run.border_m
    table = rec.demand.merge(rec.trips, on="veh", how="left")
    table["inserted"] = table["depart_s"].notna()
    end_s = rec.scenario.run.duration_s
    never = ~table["inserted"]
    table.loc[never, "insertion_delay_s"] = end_s - table.loc[never, "desired_depart_s"]
    first = rec.passages.groupby(["detector", "veh"], sort=False)["time_s"].min()
    entry_by_det = {
        det: first.xs(det) if det in first.index.get_level_values(0) else pd.Series(dtype=float)
        for det in (*ENTRY.values(), EXIT)
    }
    entry = pd.concat([entry_by_det[ENTRY["main"]], entry_by_det[ENTRY["ramp"]]])
    table["entry_s"] = table["veh"].map(entry)
    table["exit_s"] = table["veh"].map(entry_by_det[EXIT])
    table["completed"] = table["entry_s"].notna() & table["exit_s"].notna()
    table["section_travel_time_s"] = table["exit_s"] - table["entry_s"]
    table["travel_time_s"] = table["section_travel_time_s"] + table["insertion_delay_s"].fillna(0.0)
    ideal = {s: section_ideal_s(geometry, s, border) for s in ("main", "ramp")}
    table["ideal_time_s"] = table["stream"].map(ideal)
    table["section_delay_s"] = table["section_travel_time_s"] - table["ideal_time_s"]
    table["delay_s"] = table["travel_time_s"] - table["ideal_time_s"]
    columns = [
        "veh", "stream", "desired_depart_s", "inserted", "depart_s", "insertion_delay_s",
        "entry_s", "exit_s", "completed", "section_travel_time_s", "travel_time_s", "ideal_time_s",
        "section_delay_s", "delay_s", "arrival_s", "route_m", "fuel_ml", "co2_g",
    ]  # fmt: skip
    return table[columns].sort_values(["desired_depart_s", "veh"], ignore_index=True)


def _mean(values: pd.Series) -> float:
    """Mean, NaN for no values."""
    return float(values.mean()) if len(values) else math.nan


def throughput_vph(rec: RunRecords) -> float:
    """Vehicles per hour crossing the end of the measured section after the first possible arrival."""
    geometry = rec.scenario.network
    start_s = geometry.ideal_time_s("main", 0.0, geometry.trip_length_m("main") - rec.scenario.run.border_m)
    end_s = rec.scenario.run.duration_s
    exits = rec.passages[(rec.passages["detector"] == EXIT) & (rec.passages["time_s"] >= start_s)]
    if end_s <= start_s:
        return math.nan
    return float(exits["veh"].nunique()) * SECONDS_PER_HOUR / (end_s - start_s)


def collision_pairs(rec: RunRecords) -> pd.DataFrame:
    """Distinct colliding pairs: first time, steps of contact, type and place."""
    c = rec.collisions
    if c.empty:
        return pd.DataFrame(columns=["collider", "victim", "time_s", "steps", "type", "lane", "pos_m"])
    grouped = c.groupby(["collider", "victim"], sort=False)
    pairs = grouped.agg(
        time_s=("time_s", "min"),
        steps=("time_s", "size"),
        type=("type", "first"),
        lane=("lane", "first"),
        pos_m=("pos_m", "first"),
    ).reset_index()
    return pairs.sort_values("time_s", ignore_index=True)


def energy(vehicles: pd.DataFrame) -> dict[str, float]:
    """Fuel (l / 100 km) and CO2 (g / km) per stream, and the run's totals (l, kg).

    From SUMO's emissions device (every trip from its insertion, standing at a hold included). Per
    vehicle-km: the fuel and CO2 of the trips that reached the corridor's end over the distance they
    drove (SUMO's ``routeLength``); totals: every trip in the network, finished or not.
    """
    arrived = vehicles[vehicles["arrival_s"].notna()]
    out: dict[str, float] = {}
    for name, part in (
        ("mainline", arrived[arrived["stream"] == "main"]),
        ("ramp", arrived[arrived["stream"] == "ramp"]),
        ("overall", arrived),
    ):
        km = float(part["route_m"].sum()) / 1000.0
        out[f"{name}_fuel_l_per_100km"] = float(part["fuel_ml"].sum()) / 10.0 / km if km > 0 else math.nan
        out[f"{name}_co2_g_per_km"] = float(part["co2_g"].sum()) / km if km > 0 else math.nan
    out["fuel_total_l"] = float(vehicles["fuel_ml"].sum()) / 1000.0
    out["co2_total_kg"] = float(vehicles["co2_g"].sum()) / 1000.0
    return out


def ramp_service(vehicles: pd.DataFrame, duration_s: float, ideal_s: float) -> dict[str, float | int]:
    """The ramp's delays over every demanded ramp vehicle (:data:`SERVICE_METRICS`).

    A vehicle that completed the section has its delay; one that had not (waiting to enter, queued,
    still driving at the end, or gone without completing it, as a teleport can take it) counts with
    the time from its demanded departure to its arrival or the end, less the ideal time.
    """
    ramp = vehicles[vehicles["stream"] == "ramp"]
    ended_s = ramp["arrival_s"].fillna(duration_s)
    so_far = (ended_s - ramp["desired_depart_s"] - ideal_s).clip(lower=0.0)
    delays = ramp["delay_s"].where(ramp["completed"].astype(bool), so_far).to_numpy(dtype=float)
    if delays.size == 0:
        return dict(zip(SERVICE_METRICS, (math.nan, math.nan, 0), strict=True))
    p95, worst = float(np.percentile(delays, 95.0)), float(delays.max())
    figures = (p95, worst, int((delays > RAMP_WAIT_LIMIT_S).sum()))
    return dict(zip(SERVICE_METRICS, figures, strict=True))


def _waiting(vehicles: pd.DataFrame, stream: str) -> int:
    """Vehicles of ``stream`` demanded but not inserted by the end (waiting at their entry)."""
    return int((~vehicles["inserted"].astype(bool) & (vehicles["stream"] == stream)).sum())


def summary(rec: RunRecords, vehicles: pd.DataFrame) -> dict[str, Any]:
    """The run's ``summary.json`` (means over vehicles that completed the measured section)."""
    done = vehicles[vehicles["completed"]]
    main = done[done["stream"] == "main"]
    ramp = done[done["stream"] == "ramp"]
    stats = rec.statistics
    demand_counts = vehicles["stream"].value_counts()
    ramp_ideal_s = float(section_ideal_s(rec.scenario.network, "ramp", rec.scenario.run.border_m))
    return {
        "scenario": rec.scenario.name,
        "seed": rec.seed,
        "duration_s": rec.scenario.run.duration_s,
        "main_vph": rec.scenario.demand.main_vph,
        "ramp_vph": rec.scenario.demand.ramp_vph,
        "mainline_travel_time_s": _mean(main["travel_time_s"]),
        "ramp_travel_time_s": _mean(ramp["travel_time_s"]),
        "overall_travel_time_s": _mean(done["travel_time_s"]),
        "mainline_delay_s": _mean(main["delay_s"]),
        "ramp_delay_s": _mean(ramp["delay_s"]),
        "overall_delay_s": _mean(done["delay_s"]),
        "delay_basis": DELAY_BASIS,
        "mainline_section_delay_s": _mean(main["section_delay_s"]),
        "ramp_section_delay_s": _mean(ramp["section_delay_s"]),
        "overall_section_delay_s": _mean(done["section_delay_s"]),
        "mainline_section_travel_time_s": _mean(main["section_travel_time_s"]),
        "behaviour": rec.scenario.behaviour,
        "mainline_ideal_time_s": float(
            section_ideal_s(rec.scenario.network, "main", rec.scenario.run.border_m)
        ),
        "ramp_ideal_time_s": ramp_ideal_s,
        **ramp_service(vehicles, rec.scenario.run.duration_s, ramp_ideal_s),
        "throughput_vph": throughput_vph(rec),
        "vehicles_demanded": len(vehicles),
        "vehicles_demanded_main": int(demand_counts.get("main", 0)),
        "vehicles_demanded_ramp": int(demand_counts.get("ramp", 0)),
        "vehicles_inserted": int(vehicles["inserted"].sum()),
        "vehicles_completed": len(done),
        "vehicles_completed_main": len(main),
        "vehicles_completed_ramp": len(ramp),
        "insertion_backlog": int(stats["waiting"]),
        "insertion_backlog_ramp": _waiting(vehicles, "ramp"),
        "mean_insertion_delay_s": _mean(vehicles["insertion_delay_s"]),
        "mean_insertion_delay_main_s": _mean(vehicles.loc[vehicles["stream"] == "main", "insertion_delay_s"]),
        "mean_insertion_delay_ramp_s": _mean(vehicles.loc[vehicles["stream"] == "ramp", "insertion_delay_s"]),
        "collisions": len(collision_pairs(rec)),
        "collision_steps": len(rec.collisions),
        "teleports": int(stats["teleports"]),
        "emergency_brakes": int(stats["emergency_brakes"]),
        **energy(vehicles),
        "emission_class": rec.scenario.sumo.emission_class,
        "running_at_end": int(stats["running"]),
        "seed_sumo": rec.seed,
        "sumo_version": rec.sumo_version,
        "wall_s": round(rec.wall_s, 3),
    }


def cross_section_speeds(rec: RunRecords, period_s: float | None = None) -> pd.DataFrame:
    """Mean speed per cross-section and interval; ``period_s`` (a multiple of the E1 period) coarsens it."""
    cs = rec.cross_sections.copy()
    base_s = rec.scenario.run.cross_section_period_s
    if period_s is not None and period_s > base_s:
        cs["begin_s"] = np.floor(cs["begin_s"] / period_s) * period_s
        cs["weighted"] = cs["speed_mps"].fillna(0.0) * cs["vehicles"]
        cs = cs.groupby(["begin_s", "dist_m"], as_index=False).agg(
            vehicles=("vehicles", "sum"), weighted=("weighted", "sum")
        )
        cs["end_s"] = cs["begin_s"] + period_s
        cs["speed_mps"] = (cs["weighted"] / cs["vehicles"]).where(cs["vehicles"] > 0)
        cs = cs.drop(columns="weighted")
    cs["speed_kmh"] = cs["speed_mps"].map(mps_to_kmh)
    return cs
