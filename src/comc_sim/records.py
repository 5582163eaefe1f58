"""Raw records of one run: SUMO's own output files read back into tables, nothing derived yet.

SUMO writes every file named here (Parquet where SUMO 1.28 supports it); :mod:`comc_sim.metrics`
derives travel times, delays, throughput and the summary from these tables.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from comc_sim.demand import stream_of
from comc_sim.network import CorridorGeometry
from comc_sim.run_scenario import RunScenario

TRIPINFO = "sumo_tripinfo.parquet"
"""SUMO tripinfo output (with unfinished trips)."""
FCD = "sumo_fcd.parquet"
"""SUMO FCD output every ``trajectory_period_s`` (id, lane, pos, speed)."""
PASSAGES = "sumo_passages.parquet"
"""Instant induction loops at the ends of the measured section."""
CROSS_SECTIONS = "sumo_cross_sections.parquet"
"""E1 detectors at the mainline cross-sections."""
COLLISIONS = "sumo_collisions.xml"
"""SUMO collision output (with ``collision.action warn`` an ongoing contact repeats every step)."""
STATISTICS = "sumo_statistics.xml"
"""SUMO statistic output (teleports, emergency brakes, insertion backlog)."""
LOG = "sumo.log"
"""SUMO's message log."""
ROUTES = "routes.rou.xml"
"""The run's demand."""


@dataclass(frozen=True)
class RunRecords:
    """Everything SUMO recorded in one run, as tables."""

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
    """detector, veh, time_s: front bumper crossing a measured-section end."""
    fcd: pd.DataFrame
    """time_s, veh, stream, edge, lane_index, x_m, speed_mps between ``trajectory_from_m`` and
    ``trajectory_to_m`` of MP (the samples :func:`comc_sim.metrics.trajectories` keeps)."""
    cross_sections: pd.DataFrame
    """begin_s, end_s, dist_m, vehicles, flow_vph, speed_mps, harmonic_speed_mps."""
    collisions: pd.DataFrame
    """time_s, collider, victim, type, lane, pos_m: one row per step of contact."""
    statistics: dict[str, float]
    """SUMO's run statistics (loaded, inserted, running, waiting, teleports, emergency_brakes, ...)."""


def _num(series: pd.Series) -> pd.Series:
    """SUMO's Parquet strings to floats (empty or missing -> NaN)."""
    return pd.to_numeric(series, errors="coerce")


def _read_parquet(path: Path, columns: list[str]) -> pd.DataFrame:
    """``columns`` of a SUMO Parquet output, or an empty table of them.

    SUMO writes a file without columns when it has no rows (no vehicle inserted or detected in a
    very short run).
    """
    if not set(columns) <= set(pq.read_schema(path).names):
        return pd.DataFrame({name: pd.Series(dtype=object) for name in columns})
    return pd.read_parquet(path, columns=columns)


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
    raw = _read_parquet(path, ["tripinfo_id", "tripinfo_depart", "tripinfo_departDelay", "tripinfo_arrival"])
    frame = pd.DataFrame(
        {
            "veh": raw["tripinfo_id"].astype(str),
            "depart_s": _num(raw["tripinfo_depart"]),
            "insertion_delay_s": _num(raw["tripinfo_departDelay"]),
            "arrival_s": _num(raw["tripinfo_arrival"]),
        }
    )
    frame.loc[frame["arrival_s"] < 0, "arrival_s"] = float("nan")
    return frame


def read_passages(path: Path) -> pd.DataFrame:
    """Front-bumper crossings ("enter" events) of the instant induction loops."""
    raw = _read_parquet(path, ["instantOut_state", "instantOut_id", "instantOut_vehID", "instantOut_time"])
    enter = raw[raw["instantOut_state"] == "enter"]
    return pd.DataFrame(
        {
            "detector": enter["instantOut_id"].astype(str).to_numpy(),
            "veh": enter["instantOut_vehID"].astype(str).to_numpy(),
            "time_s": _num(enter["instantOut_time"]).to_numpy(),
        }
    )


def read_fcd(
    path: Path, geometry: CorridorGeometry, x_range_m: tuple[float, float] | None = None
) -> pd.DataFrame:
    """FCD samples with each vehicle's signed position relative to MP (within ``x_range_m``, ends included).

    Ids and lanes are read as Arrow dictionaries and their few thousand distinct values mapped, not
    a million strings per column; the string columns are built in Arrow, for the kept rows only.
    """
    columns = ["timestep_time", "vehicle_id", "vehicle_lane", "vehicle_pos", "vehicle_speed"]
    if not set(columns) <= set(pq.read_schema(path).names):  # SUMO wrote no columns: no vehicle
        return pd.DataFrame(
            {
                **{name: pd.Series(dtype=object) for name in ("time_s", "veh", "stream", "edge")},
                "lane_index": pd.Series(dtype=int),
                **{name: pd.Series(dtype=float) for name in ("x_m", "speed_mps")},
            }
        )
    table = pq.read_table(path, columns=columns, read_dictionary=["vehicle_id", "vehicle_lane"])
    table = table.filter(pc.is_valid(table["vehicle_id"])).unify_dictionaries().combine_chunks()
    lane = _dictionary(table["vehicle_lane"])
    lanes = pd.Series(lane.dictionary.to_pylist(), dtype=object)
    edge_of = lanes.str.rsplit("_", n=1).str[0]
    index_of = lanes.str.rsplit("_", n=1).str[1].astype(int)
    start_of = edge_of.map({e: geometry.edge_start_x_m(e) for e in geometry.edge_lengths_m()})
    x_m = start_of.to_numpy(dtype=float)[lane.indices.to_numpy(zero_copy_only=False)]
    x_m += table["vehicle_pos"].to_numpy().astype(float)
    if x_range_m is not None:
        keep = (x_m >= x_range_m[0]) & (x_m <= x_range_m[1])
        table, x_m = table.filter(pa.array(keep)), x_m[keep]
    veh, lane = (_dictionary(table[name]) for name in ("vehicle_id", "vehicle_lane"))
    vehs = veh.dictionary.to_pylist()
    return pd.DataFrame(
        {
            "time_s": table["timestep_time"].to_numpy(),
            "veh": _strings(vehs, veh.indices),
            "stream": _strings([v.split(".", 1)[0] for v in vehs], veh.indices),
            "edge": _strings(edge_of.to_list(), lane.indices),
            "lane_index": index_of.to_numpy()[lane.indices.to_numpy(zero_copy_only=False)],
            "x_m": x_m,
            "speed_mps": table["vehicle_speed"].to_numpy().astype(float),
        }
    )


STRING_DTYPE = pd.Series(["x"]).dtype
"""The dtype pandas gives a column of strings (pandas 3: its Arrow-backed ``str``; pandas 2: object)."""


def _dictionary(column: pa.ChunkedArray) -> pa.DictionaryArray:
    """The one chunk of a combined dictionary column (an empty one if it has none)."""
    if column.num_chunks:
        return column.chunk(0)
    return pa.array([], column.type)


def _strings(distinct: list[str], indices: pa.Array) -> object:
    """The column of ``distinct[i]`` for every ``i`` of ``indices``, in pandas' own string dtype."""
    taken = pa.array(distinct, pa.large_string()).take(indices)  # the type pandas keeps its strings in
    if isinstance(STRING_DTYPE, pd.StringDtype):
        return pd.array(taken, dtype=STRING_DTYPE)
    return taken.to_numpy(zero_copy_only=False)  # pandas 2: strings are Python objects


def read_cross_sections(path: Path) -> pd.DataFrame:
    """E1 intervals per cross-section (speeds NaN where no vehicle passed)."""
    raw = pd.read_parquet(path)
    speed = raw["interval_speed"].astype(float)
    harmonic = raw["interval_harmonicMeanSpeed"].astype(float)
    frame = pd.DataFrame(
        {
            "begin_s": raw["interval_begin"].astype(float),
            "end_s": raw["interval_end"].astype(float),
            "dist_m": raw["interval_id"].astype(str).str.removeprefix("xs_").astype(float),
            "vehicles": raw["interval_nVehContrib"].astype(int),
            "flow_vph": raw["interval_flow"].astype(float),
            "speed_mps": speed.where(speed >= 0),
            "harmonic_speed_mps": harmonic.where(harmonic >= 0),
        }
    )
    return frame.sort_values(["begin_s", "dist_m"], ignore_index=True)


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
    }


def read_run(out_dir: Path, scenario: RunScenario, seed: int, sumo_version: str, wall_s: float) -> RunRecords:
    """Read every SUMO output of a finished run."""
    geometry = scenario.network
    return RunRecords(
        out_dir=out_dir,
        scenario=scenario,
        seed=seed,
        sumo_version=sumo_version,
        wall_s=wall_s,
        demand=read_demand(out_dir / ROUTES),
        trips=read_trips(out_dir / TRIPINFO),
        passages=read_passages(out_dir / PASSAGES),
        fcd=read_fcd(out_dir / FCD, geometry, (scenario.run.trajectory_from_m, scenario.run.trajectory_to_m)),
        cross_sections=read_cross_sections(out_dir / CROSS_SECTIONS),
        collisions=read_collisions(out_dir / COLLISIONS),
        statistics=read_statistics(out_dir / STATISTICS),
    )
