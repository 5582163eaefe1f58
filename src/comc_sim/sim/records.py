"""Raw records of one run: SUMO's own output files read back into tables, nothing derived yet.

SUMO writes every file named here (Parquet where SUMO 1.28 supports it); :mod:`comc_sim.sim.metrics`
derives travel times, delays, throughput and the summary from these tables. The FCD alone is not
read into a table: :func:`write_trajectories` streams it into the run's trajectories table.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from comc_sim.corridor.demand import stream_of
from comc_sim.corridor.network import CorridorGeometry, split_lane_detector
from comc_sim.corridor.scenario import RunScenario
from comc_sim.sim.sumo_files import (  # the names of the files read here, for the readers' imports
    COLLISIONS,
    CROSS_SECTIONS,
    LANE_CHANGES,
    PASSAGES,
    ROUTES,
    STATISTICS,
    TRIPINFO,
)


@dataclass(frozen=True)
class RunRecords:
    """Everything SUMO recorded in one run, as tables (the FCD apart: :func:`write_trajectories`)."""

    out_dir: Path
    scenario: RunScenario
    seed: int
    sumo_version: str
    wall_s: float
    demand: pd.DataFrame
    """veh, stream, desired_depart_s: every demanded vehicle."""
    trips: pd.DataFrame
    """veh, depart_s, insertion_delay_s, arrival_s (NaN if unfinished)."""
    passages: pd.DataFrame
    """detector, veh, time_s, lane: front bumper crossing a measured-section end (lane: the mainline lane)."""
    cross_sections: pd.DataFrame
    """begin_s, end_s, dist_m, vehicles, flow_vph, speed_mps, harmonic_speed_mps: all lanes together."""
    lane_cross_sections: pd.DataFrame
    """The same per mainline lane (``lane``, 0 the merge lane), with ``occupancy_pct``."""
    collisions: pd.DataFrame
    """time_s, collider, victim, type, lane, pos_m: one row per step of contact."""
    statistics: dict[str, float]
    """SUMO's run statistics (loaded, inserted, running, waiting, teleports, emergency_brakes, ...)."""
    lane_changes: pd.DataFrame
    """time_s, veh, stream, edge, from_lane, to_lane, x_m, speed_mps, reason: every lane change SUMO
    made (:func:`read_lane_changes`; empty on a one-lane freeway, where SUMO is not asked for them)."""


def _num(series: pd.Series) -> pd.Series:
    """SUMO's Parquet strings to floats (empty or missing -> NaN)."""
    return pd.to_numeric(series, errors="coerce")


def _read_parquet(path: Path, columns: list[str], optional: list[str] | None = None) -> pd.DataFrame:
    """``columns`` of a SUMO Parquet output, or an empty table of them; ``optional`` ones NaN if absent.

    SUMO writes a file without columns when it has no rows (no vehicle inserted or detected in a
    very short run). An optional column is one an older run folder may lack (its tripinfo before
    the emissions device).
    """
    optional = optional or []
    names = set(pq.read_schema(path).names)
    if not set(columns) <= names:
        return pd.DataFrame({name: pd.Series(dtype=object) for name in (*columns, *optional)})
    frame = pd.read_parquet(path, columns=[*columns, *(c for c in optional if c in names)])
    for name in optional:
        if name not in frame:
            frame[name] = float("nan")
    return frame


def read_demand(path: Path) -> pd.DataFrame:
    """Demanded vehicles from the route file."""
    rows = [
        (el.get("id", ""), float(el.get("depart", "nan"))) for el in ET.parse(path).getroot().iter("vehicle")
    ]
    frame = pd.DataFrame(rows, columns=["veh", "desired_depart_s"])
    frame.insert(1, "stream", frame["veh"].map(stream_of))
    return frame


def read_trips(path: Path) -> pd.DataFrame:
    """Insertion and arrival times from SUMO's tripinfo (unfinished trips have arrival NaN)."""
    columns = ["tripinfo_id", "tripinfo_depart", "tripinfo_departDelay", "tripinfo_arrival"]
    energy = ["tripinfo_routeLength", "emissions_fuel_abs", "emissions_CO2_abs"]
    raw = _read_parquet(path, columns, optional=energy)
    frame = pd.DataFrame(
        {
            "veh": raw["tripinfo_id"].astype(str),
            "depart_s": _num(raw["tripinfo_depart"]),
            "insertion_delay_s": _num(raw["tripinfo_departDelay"]),
            "arrival_s": _num(raw["tripinfo_arrival"]),
            "route_m": _num(raw["tripinfo_routeLength"]),
            "fuel_ml": _num(raw["emissions_fuel_abs"]),  # ml: emissions.volumetric-fuel
            "co2_g": _num(raw["emissions_CO2_abs"]) / 1000.0,  # SUMO gives mg
        }
    )
    frame.loc[frame["arrival_s"] < 0, "arrival_s"] = float("nan")
    return frame


def read_passages(path: Path) -> pd.DataFrame:
    """Front-bumper crossings ("enter" events) of the instant induction loops."""
    raw = _read_parquet(path, ["instantOut_state", "instantOut_id", "instantOut_vehID", "instantOut_time"])
    enter = raw[raw["instantOut_state"] == "enter"]
    detectors = [split_lane_detector(d) for d in enter["instantOut_id"].astype(str)]
    return pd.DataFrame(
        {
            "detector": [d for d, _ in detectors],
            "veh": enter["instantOut_vehID"].astype(str).to_numpy(),
            "time_s": _num(enter["instantOut_time"]).to_numpy(),
            "lane": np.asarray([k for _, k in detectors], dtype=np.int64),
        }
    )


TRAJECTORY_SCHEMA = pa.schema(
    [
        ("time_s", pa.float64()),
        ("veh", pa.large_string()),
        ("stream", pa.large_string()),
        ("x_m", pa.float64()),
        ("speed_mps", pa.float64()),
        ("edge", pa.large_string()),
        ("lane_index", pa.int64()),
    ]
)
"""The run's ``trajectories`` table: FCD samples with each vehicle's signed position x_m relative to MP."""

STRINGS = ["veh", "stream", "edge"]
"""The trajectories' string columns: Parquet dictionary-encodes them (a few thousand distinct values)."""
NUMBERS = ["time_s", "x_m", "speed_mps", "lane_index"]
"""Its numeric columns: the ones with min/max statistics (those of a million strings cost a fifth of
the write and filter nothing)."""

FCD_BATCH_ROWS = 1 << 15
"""FCD rows converted at a time: the conversion's memory is bounded by this, not by the run's length
(2C, 1800 s: the run's peak 139 MiB with 32768 rows, 150 MiB with 131072, equally fast)."""


def write_trajectories(
    fcd_path: Path, out_path: Path, geometry: CorridorGeometry, x_range_m: tuple[float, float]
) -> int:
    """Write the FCD samples within ``x_range_m`` of MP (ends included) as ``out_path``; return the rows.

    The 1 s FCD of a 7200 s run holds about a million samples: they are streamed a batch at a time
    from SUMO's Parquet into the table (:data:`TRAJECTORY_SCHEMA`), never held whole. Ids and lanes
    are read as Arrow dictionaries, so each batch maps its few hundred distinct values, not every
    sample's string.
    """
    columns = ["timestep_time", "vehicle_id", "vehicle_lane", "vehicle_pos", "vehicle_speed"]
    rows = 0
    with pq.ParquetWriter(
        out_path, TRAJECTORY_SCHEMA, use_dictionary=STRINGS, write_statistics=NUMBERS
    ) as writer:
        if not set(columns) <= set(pq.read_schema(fcd_path).names):  # SUMO wrote no columns: no vehicle
            writer.write_table(TRAJECTORY_SCHEMA.empty_table())
            return 0
        source = pq.ParquetFile(fcd_path, read_dictionary=["vehicle_id", "vehicle_lane"])
        for batch in source.iter_batches(batch_size=FCD_BATCH_ROWS, columns=columns, use_threads=False):
            kept = _trajectory_batch(batch, geometry, x_range_m)
            writer.write_batch(kept)
            rows += kept.num_rows
    return rows


def _trajectory_batch(
    batch: pa.RecordBatch, geometry: CorridorGeometry, x_range_m: tuple[float, float]
) -> pa.RecordBatch:
    """One batch of SUMO's FCD as rows of the trajectories table, those within ``x_range_m`` only."""
    batch = batch.filter(pc.is_valid(batch.column("vehicle_id")))
    lane = batch.column("vehicle_lane")
    names = [name.rsplit("_", 1) for name in lane.dictionary.to_pylist()]
    edges = [edge for edge, _ in names]
    known = geometry.edge_lengths_m()  # internal lanes (":...") have no x: NaN, never kept
    start_of = np.array([geometry.edge_start_x_m(e) if e in known else np.nan for e in edges], dtype=float)
    x_m = start_of[lane.indices.to_numpy(zero_copy_only=False)]
    x_m += batch.column("vehicle_pos").to_numpy(zero_copy_only=False).astype(float)
    keep = pa.array((x_m >= x_range_m[0]) & (x_m <= x_range_m[1]))
    veh, lane = batch.column("vehicle_id").filter(keep), lane.filter(keep)
    vehs = veh.dictionary.to_pylist()
    return pa.RecordBatch.from_arrays(
        [
            batch.column("timestep_time").filter(keep),
            _take(vehs, veh.indices),
            _take([v.split(".", 1)[0] for v in vehs], veh.indices),
            pa.array(x_m).filter(keep),
            batch.column("vehicle_speed").filter(keep).cast(pa.float64()),
            _take(edges, lane.indices),
            pa.array([int(index) for _, index in names], pa.int64()).take(lane.indices),
        ],
        schema=TRAJECTORY_SCHEMA,
    )


def _take(distinct: list[str], indices: pa.Array) -> pa.Array:
    """The strings ``distinct[i]`` for every ``i`` of ``indices``."""
    return pa.array(distinct, pa.large_string()).take(indices)


def read_lane_cross_sections(path: Path) -> pd.DataFrame:
    """E1 intervals per cross-section and mainline lane (speeds NaN where no vehicle passed)."""
    raw = pd.read_parquet(path)
    speed = raw["interval_speed"].astype(float)
    harmonic = raw["interval_harmonicMeanSpeed"].astype(float)
    detectors = [split_lane_detector(d) for d in raw["interval_id"].astype(str)]
    frame = pd.DataFrame(
        {
            "begin_s": raw["interval_begin"].astype(float),
            "end_s": raw["interval_end"].astype(float),
            "dist_m": [float(d.removeprefix("xs_")) for d, _ in detectors],
            "lane": np.asarray([k for _, k in detectors], dtype=np.int64),
            "vehicles": raw["interval_nVehContrib"].astype(int),
            "flow_vph": raw["interval_flow"].astype(float),
            "speed_mps": speed.where(speed >= 0),
            "harmonic_speed_mps": harmonic.where(harmonic >= 0),
            "occupancy_pct": raw["interval_occupancy"].astype(float),
        }
    )
    return frame.sort_values(["begin_s", "dist_m", "lane"], ignore_index=True)


def pool_lanes(lanes: pd.DataFrame) -> pd.DataFrame:
    """Cross-section intervals of all lanes together; one lane's table is returned as it was.

    Vehicles and flows add up; the speeds are the mean over every vehicle that passed, arithmetic
    and harmonic.
    """
    columns = ["begin_s", "end_s", "dist_m", "vehicles", "flow_vph", "speed_mps", "harmonic_speed_mps"]
    if lanes.empty or lanes["lane"].nunique() == 1:
        return lanes[columns].reset_index(drop=True)
    n = lanes["vehicles"]
    work = lanes.assign(
        weighted=(lanes["speed_mps"] * n).fillna(0.0),
        inverse=(n / lanes["harmonic_speed_mps"]).where(n > 0, 0.0),
    )
    pooled = work.groupby(["begin_s", "end_s", "dist_m"], as_index=False).agg(
        vehicles=("vehicles", "sum"), flow_vph=("flow_vph", "sum"), weighted=("weighted", "sum"),
        inverse=("inverse", "sum"),
    )  # fmt: skip
    passed = pooled["vehicles"] > 0
    pooled["speed_mps"] = (pooled["weighted"] / pooled["vehicles"]).where(passed)
    pooled["harmonic_speed_mps"] = (pooled["vehicles"] / pooled["inverse"]).where(passed)
    return pooled[columns].sort_values(["begin_s", "dist_m"], ignore_index=True)


def read_collisions(path: Path) -> pd.DataFrame:
    """Collision events (one row per step of contact)."""
    rows = [
        (
            float(el.get("time", "nan")),
            el.get("collider", ""),
            el.get("victim", ""),
            el.get("type", ""),
            el.get("lane", ""),
            float(el.get("pos", "nan")),
        )
        for el in ET.parse(path).getroot().iter("collision")
    ]
    return pd.DataFrame(rows, columns=["time_s", "collider", "victim", "type", "lane", "pos_m"])


LANE_CHANGE_COLUMNS = [
    "time_s", "veh", "stream", "edge", "from_lane", "to_lane", "x_m", "speed_mps", "reason",
]  # fmt: skip
"""The lane-change table's columns: lanes are mainline lanes (0 the merge lane, -1 the acceleration lane)."""


def read_lane_changes(path: Path, geometry: CorridorGeometry) -> pd.DataFrame:
    """SUMO's lane-change output as a table (empty when the file is absent)."""
    if not path.exists():
        return pd.DataFrame({name: pd.Series(dtype=object) for name in LANE_CHANGE_COLUMNS})
    rows = []
    for el in ET.parse(path).getroot().iter("change"):
        from_lane, to_lane = el.get("from", ""), el.get("to", "")
        edge, _, from_index = from_lane.rpartition("_")
        to_index = to_lane.rpartition("_")[2]
        veh = el.get("id", "")
        rows.append((
            float(el.get("time", "nan")), veh, stream_of(veh), edge,
            geometry.main_lane_of(edge, int(from_index)), geometry.main_lane_of(edge, int(to_index)),
            geometry.x_m(edge, float(el.get("pos", "nan"))), float(el.get("speed", "nan")),
            el.get("reason", ""),
        ))  # fmt: skip
    return pd.DataFrame(rows, columns=LANE_CHANGE_COLUMNS)


def read_statistics(path: Path) -> dict[str, float]:
    """The counters of SUMO's statistic output."""
    root = ET.parse(path).getroot()

    def attr(tag: str, name: str) -> float:
        el = root.find(tag)
        return float(el.get(name, "nan")) if el is not None else float("nan")

    return {
        "loaded": attr("vehicles", "loaded"),
        "inserted": attr("vehicles", "inserted"),
        "running": attr("vehicles", "running"),
        "waiting": attr("vehicles", "waiting"),
        "teleports": attr("teleports", "total"),
        "teleports_jam": attr("teleports", "jam"),
        "teleports_yield": attr("teleports", "yield"),
        "teleports_wrong_lane": attr("teleports", "wrongLane"),
        "collisions": attr("safety", "collisions"),
        "emergency_stops": attr("safety", "emergencyStops"),
        "emergency_brakes": attr("safety", "emergencyBraking"),
        "sumo_duration_s": attr("performance", "clockDuration"),
        "sumo_end_s": attr("performance", "end"),
    }


class StoppedEarlyError(RuntimeError):
    """SUMO ended before the run's horizon: the run is not one (its outputs stop part-way)."""


def check_horizon(end_s: float, horizon_s: float, step_s: float, out_dir: Path) -> None:
    """Refuse a run whose SUMO stopped short of ``horizon_s`` (its statistic output's end time).

    A signal to the SUMO process, such as SIGTERM or SIGINT to a batch's process group, makes SUMO
    end the simulation and write its outputs as if it had finished ("Simulation ended at time:
    2667.00. Reason: Interrupted."). Read as a run, such outputs would be a run of 2667 s counted
    as one of the whole horizon, with the vehicles still to come counted as never inserted.
    """
    if math.isfinite(end_s) and end_s < horizon_s - step_s / 2:
        raise StoppedEarlyError(
            f"{out_dir}: SUMO stopped at {end_s:.2f} s of the {horizon_s:.2f} s horizon (see its "
            "sumo.log: interrupted?); the run is not complete"
        )


def read_run(out_dir: Path, scenario: RunScenario, seed: int, sumo_version: str, wall_s: float) -> RunRecords:
    """Read every SUMO output of a finished run."""
    statistics = read_statistics(out_dir / STATISTICS)
    check_horizon(statistics["sumo_end_s"], scenario.run.duration_s, scenario.run.step_length_s, out_dir)
    lanes = read_lane_cross_sections(out_dir / CROSS_SECTIONS)
    return RunRecords(
        out_dir=out_dir,
        scenario=scenario,
        seed=seed,
        sumo_version=sumo_version,
        wall_s=wall_s,
        demand=read_demand(out_dir / ROUTES),
        trips=read_trips(out_dir / TRIPINFO),
        passages=read_passages(out_dir / PASSAGES),
        cross_sections=pool_lanes(lanes),
        lane_cross_sections=lanes,
        collisions=read_collisions(out_dir / COLLISIONS),
        statistics=statistics,
        lane_changes=read_lane_changes(out_dir / LANE_CHANGES, scenario.network),
    )
