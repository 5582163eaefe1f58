"""Why one controller's runs collide or brake hard: every event classed by place, streams and lane changes.

For every run of ``--controller`` (default ``base``) in a batch folder, each collision of
``collisions.csv`` and each emergency brake of ``sumo.log`` is placed on a section of the corridor
(ramp, acceleration lane ``acc_0``, through lane at the merge ``acc_1``, ``main_up``, ``main_down``)
and given the streams of the two vehicles (the one that hit or braked, and the one ahead of it), and
whether either changed lane within ``LANE_CHANGE_WINDOW_S`` before it. Lane changes come from the
run's ``trajectories.parquet`` (one sample per vehicle per ``trajectory_period_s``, so a change is
known to the sampling period); a move between two lanes the run's ``corridor.net.xml`` does not
connect is a lane change. Speeds at contact come from SUMO's ``sumo_collisions.xml``.
Writes one row per event to ``CONTROLLER_safety.csv`` (``base_safety.csv``) in the batch folder
(or ``--out``), and the counts by class and scenario as Markdown tables to the ``.md`` beside it and
to the terminal (``--compare``: other controllers' tables as well, without a CSV):

    .venv/bin/python scripts/base_safety.py /tmp/regen/runs/regenerate/paper --compare comc-oracle alinea
    .venv/bin/python scripts/base_safety.py BATCH --controller alinea --out /tmp/alinea_safety.csv
"""

from __future__ import annotations

import argparse
import json
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import sumolib

from comc_sim.corridor.network import ACC, MAIN_DOWN, MAIN_UP, RAMP, RAMP_END, CorridorGeometry

LANE_CHANGE_WINDOW_S = 5.0
"""A lane change counts for an event when it ended less than this many seconds before it (s)."""

CREEP_SPEED_MPS = 1.0
"""A contact below this collider speed is a creep into a (nearly) standing leader, not a crash (m/s)."""

SECTIONS = {
    f"{RAMP}_0": "ramp",
    f"{RAMP_END}_0": "ramp",
    f"{ACC}_0": "acc_0",
    f"{ACC}_1": "acc_1",
    f"{MAIN_UP}_0": "main_up",
    f"{MAIN_DOWN}_0": "main_down",
}
"""Lane -> section of the corridor (internal junction lanes are ``junction``)."""

LINES = {
    "through": {f"{MAIN_UP}_0", f"{ACC}_1", f"{MAIN_DOWN}_0"},
    "ramp": {f"{RAMP}_0", f"{RAMP_END}_0", f"{ACC}_0"},
}
"""The two lines of vehicles one behind the other: a vehicle's leader is the next one on its line."""

CLASSES = (
    "merge: cut-in (vehicle ahead changed lane < 5 s before)",
    "merge: own lane change (changed lane < 5 s before)",
    "queue on acc_0, ramp behind ramp (no lane change)",
    "queue on acc_1 beside the merge (no lane change)",
    "stop-and-go on main_up (no lane change)",
    "elsewhere: ramp, main_down (no lane change)",
)
"""The event classes, in the order of the tables: a lane change in the window decides first (the
later of the two vehicles' changes), then the section."""

SECTION_CLASS = {"acc_0": CLASSES[2], "acc_1": CLASSES[3], "main_up": CLASSES[4]}
"""The class of an event without a recent lane change, by section (others: the last class)."""

EMPTY = pd.DataFrame({"time_s": [], "x_m": [], "speed_mps": []})
"""The samples of a vehicle that was never recorded."""

EMERGENCY = re.compile(
    r"Vehicle '(?P<veh>[^']+)' performs emergency braking on lane '(?P<lane>[^']+)' "
    r"with decel=(?P<decel>[-0-9.]+), wished=(?P<wished>[-0-9.]+), severity=(?P<severity>[-0-9.]+), "
    r"time=(?P<time>[0-9]+(?:\.[0-9]+)?)"
)
"""An emergency brake in ``sumo.log``."""


@dataclass(frozen=True)
class Event:
    """One collision or emergency brake, with what is known of the two vehicles."""

    run: str
    scenario: str
    seed: int
    kind: str
    time_s: float
    lane: str
    section: str
    pos_m: float
    vehicles: str
    streams: str
    ego_changed_lane: bool | None
    ahead_changed_lane: bool | None
    ego_lane_change_s: float
    ahead_lane_change_s: float
    speed_mps: float
    speed_diff_mps: float
    contact: str
    decel_mps2: float
    event_class: str


@dataclass(frozen=True)
class Run:
    """The data of one run needed to class its events."""

    name: str
    scenario: str
    seed: int
    by_veh: dict[str, pd.DataFrame]
    by_time: pd.DataFrame
    changes: pd.DataFrame
    streams: dict[str, str]
    edge_start_m: dict[str, float]


def lane_changes(traj: pd.DataFrame, net_file: Path) -> pd.DataFrame:
    """Every move between two samples of a vehicle from a lane to one the network does not connect it to.

    Columns ``veh``, ``from_lane``, ``to_lane``, ``t0_s``, ``t1_s`` (the change happened in between).
    """
    net = sumolib.net.readNet(str(net_file))
    follows = {
        lane.getID(): {c.getToLane().getID() for c in lane.getOutgoing()}
        for edge in net.getEdges()
        for lane in edge.getLanes()
    }
    s = traj.sort_values(["veh", "time_s"], kind="stable")
    lane = (s["edge"] + "_" + s["lane_index"].astype(str)).to_numpy()
    veh = s["veh"].to_numpy()
    t = s["time_s"].to_numpy(dtype=float)
    moved = (veh[1:] == veh[:-1]) & (lane[1:] != lane[:-1])
    idx = np.flatnonzero(moved)
    rows = [
        (veh[i], lane[i], lane[i + 1], t[i], t[i + 1])
        for i in idx
        if lane[i + 1] not in follows.get(lane[i], set())
    ]
    return pd.DataFrame(rows, columns=["veh", "from_lane", "to_lane", "t0_s", "t1_s"])


def load_run(run_dir: Path) -> Run:
    """Trajectories, lane changes, streams and edge positions of one run folder."""
    summary = json.loads((run_dir / "summary.json").read_text())
    config = json.loads((run_dir / "config.json").read_text())
    geometry = CorridorGeometry(**config["scenario"]["network"])
    traj = pd.read_parquet(run_dir / "trajectories.parquet")
    traj["lane"] = traj["edge"] + "_" + traj["lane_index"].astype(str)
    vehicles = pd.read_parquet(run_dir / "vehicles.parquet", columns=["veh", "stream"])
    return Run(
        name=run_dir.name,
        scenario=str(summary["scenario"]),
        seed=int(summary["seed"]),
        by_veh={str(v): g for v, g in traj.groupby("veh", sort=False)},
        by_time=traj.set_index("time_s").sort_index(),
        changes=lane_changes(traj, run_dir / "corridor.net.xml"),
        streams=dict(zip(vehicles["veh"], vehicles["stream"], strict=True)),
        edge_start_m={e: geometry.edge_start_x_m(e) for e in geometry.edge_lengths_m()},
    )


@dataclass(frozen=True)
class RecentChange:
    """A vehicle's latest lane change in the ``LANE_CHANGE_WINDOW_S`` before an event."""

    recorded: bool
    """Whether the vehicle has samples in the window (upstream of the recorded range it is on the
    single-lane ``main_up``, where nobody can change lane)."""
    at_s: float
    """First sample on the new lane (the change happened in the sampling period before); NaN: none."""

    @property
    def changed(self) -> bool | None:
        """Whether it changed lane (None when it was not recorded)."""
        return not math.isnan(self.at_s) if self.recorded else None


def recent_change(run: Run, veh: str | None, time_s: float, lane_at_event: str | None = None) -> RecentChange:
    """The latest lane change of ``veh`` that ended less than ``LANE_CHANGE_WINDOW_S`` before ``time_s``.

    A change in the sampling period around ``time_s`` counts unless the vehicle was still on the
    lane it left at the event (``lane_at_event``).
    """
    if veh is None:
        return RecentChange(recorded=False, at_s=math.nan)
    c = run.changes[run.changes["veh"] == veh]
    c = c[(c["t1_s"] > time_s - LANE_CHANGE_WINDOW_S) & (c["t0_s"] < time_s)]
    if lane_at_event is not None:
        c = c[~((c["t1_s"] > time_s) & (c["from_lane"] == lane_at_event))]
    if not c.empty:
        return RecentChange(recorded=True, at_s=float(c["t1_s"].max()))
    own = run.by_veh.get(veh, EMPTY)
    recorded = bool(own["time_s"].between(time_s - LANE_CHANGE_WINDOW_S, time_s + 1).any())
    return RecentChange(recorded=recorded, at_s=math.nan)


def sample_after(run: Run, veh: str, time_s: float) -> pd.DataFrame:
    """The vehicle's first sample at or after ``time_s``, within one second (empty if none)."""
    own = run.by_veh.get(veh, EMPTY)
    return own[own["time_s"].between(time_s, time_s + 1.0)].head(1)


def lane_pos_m(run: Run, veh: str, time_s: float, lane: str) -> float:
    """Position on ``lane`` at the first sample at or after ``time_s`` (NaN if not recorded)."""
    own = sample_after(run, veh, time_s)
    edge = lane.rsplit("_", 1)[0]
    if own.empty or edge not in run.edge_start_m:
        return math.nan
    return float(own["x_m"].to_numpy()[0]) - run.edge_start_m[edge]


def stream_of(run: Run, veh: str | None) -> str:
    """``main`` or ``ramp`` (``-`` when there is no vehicle)."""
    if veh is None:
        return "-"
    return run.streams.get(veh, veh.split(".")[0])


def leader_at(run: Run, veh: str, time_s: float, lane: str) -> tuple[str | None, float, float]:
    """(leader, own speed, leader speed): the next vehicle on the line at the first sample after ``time_s``.

    The sample at or after the event is used so that a vehicle that cut in is already on the line.
    """
    line = next((members for members in LINES.values() if lane in members), {lane})
    own = sample_after(run, veh, time_s)
    if own.empty:
        return None, math.nan, math.nan
    t, x, v = (float(own[c].to_numpy()[0]) for c in ("time_s", "x_m", "speed_mps"))
    now = run.by_time.loc[[t]]
    at = now[now["lane"].isin(line) & (now["x_m"] > x)]
    if at.empty:
        return None, v, math.nan
    i = int(np.argmin(at["x_m"].to_numpy()))
    return str(at["veh"].to_numpy()[i]), v, float(at["speed_mps"].to_numpy()[i])


def event_class(section: str, ego: RecentChange, ahead: RecentChange) -> str:
    """The class of an event (:data:`CLASSES`): the later of two recent lane changes, else the place."""
    if ahead.changed and not (ego.changed and ego.at_s > ahead.at_s):
        return CLASSES[0]
    if ego.changed:
        return CLASSES[1]
    return SECTION_CLASS.get(section, CLASSES[-1])


def contact_speeds(run_dir: Path) -> dict[tuple[str, str, float], tuple[float, float]]:
    """(collider, victim, time) -> (collider speed, victim speed) at contact, from SUMO's collision output."""
    path = run_dir / "sumo_collisions.xml"
    out: dict[tuple[str, str, float], tuple[float, float]] = {}
    if not path.is_file():
        return out
    for c in ET.parse(path).getroot().iter("collision"):
        key = (c.get("collider", ""), c.get("victim", ""), round(float(c.get("time", "nan")), 3))
        out.setdefault(key, (float(c.get("colliderSpeed", "nan")), float(c.get("victimSpeed", "nan"))))
    return out


def contact_kind(collider_speed_mps: float) -> str:
    """``creep`` below :data:`CREEP_SPEED_MPS`, else ``moving`` (empty when the speed is unknown)."""
    if math.isnan(collider_speed_mps):
        return ""
    return "creep" if collider_speed_mps < CREEP_SPEED_MPS else "moving"


def make_event(
    run: Run, kind: str, time_s: float, lane: str, pos_m: float, pair: tuple[str, str | None],
    changes: tuple[RecentChange, RecentChange], speeds: tuple[float, float], contact: str, decel_mps2: float,
) -> Event:
    """One classed event: ``pair`` is (the vehicle that hit or braked, the one ahead), ``changes`` theirs."""
    section = SECTIONS.get(lane, "junction")
    (veh, ahead_veh), (ego, ahead) = pair, changes
    return Event(
        run=run.name, scenario=run.scenario, seed=run.seed, kind=kind, time_s=time_s, lane=lane,
        section=section, pos_m=pos_m, vehicles=f"{veh}>{ahead_veh or '-'}",
        streams=f"{stream_of(run, veh)}>{stream_of(run, ahead_veh)}",
        ego_changed_lane=ego.changed, ahead_changed_lane=ahead.changed, ego_lane_change_s=ego.at_s,
        ahead_lane_change_s=ahead.at_s, speed_mps=speeds[0], speed_diff_mps=speeds[0] - speeds[1],
        contact=contact, decel_mps2=decel_mps2, event_class=event_class(section, ego, ahead),
    )  # fmt: skip


def collisions(run: Run, run_dir: Path) -> list[Event]:
    """The run's collisions (``collisions.csv``), classed."""
    table = pd.read_csv(run_dir / "collisions.csv")
    speeds = contact_speeds(run_dir)
    out = []
    colliders, victims, lanes = (table[c].astype(str).tolist() for c in ("collider", "victim", "lane"))
    times, positions = (table[c].astype(float).tolist() for c in ("time_s", "pos_m"))
    for collider, victim, lane, t, pos in zip(colliders, victims, lanes, times, positions, strict=True):
        changes = (recent_change(run, collider, t, lane), recent_change(run, victim, t, lane))
        v = speeds.get((collider, victim, round(t, 3)), (math.nan, math.nan))
        pair = (collider, victim)
        out.append(make_event(run, "collision", t, lane, pos, pair, changes, v, contact_kind(v[0]), math.nan))
    return out


def emergency_brakes(run: Run, run_dir: Path) -> list[Event]:
    """The run's emergency brakes (``sumo.log``), classed by the vehicle braking and the one ahead of it."""
    log = (run_dir / "sumo.log").read_text(errors="replace") if (run_dir / "sumo.log").is_file() else ""
    out = []
    for m in EMERGENCY.finditer(log):
        veh, lane, t = m["veh"], m["lane"], float(m["time"])
        leader, v_own, v_leader = leader_at(run, veh, t, lane)
        changes = (recent_change(run, veh, t, lane), recent_change(run, leader, t))
        pos = lane_pos_m(run, veh, t, lane)
        v, decel = (v_own, v_leader), float(m["decel"])
        out.append(make_event(run, "emergency_brake", t, lane, pos, (veh, leader), changes, v, "", decel))
    return out


def complete_runs(batch_dir: Path, controller: str) -> list[Path]:
    """The run folders of ``controller`` in ``batch_dir/runs`` that finished (have a ``summary.json``)."""
    runs = sorted((batch_dir / "runs").glob(f"*-{controller}-s*"))
    return [r for r in runs if (r / "summary.json").is_file()]


def classify(runs: list[Path]) -> pd.DataFrame:
    """One row per collision and emergency brake of every run folder."""
    events: list[Event] = []
    for run_dir in runs:
        run = load_run(run_dir)
        events += collisions(run, run_dir) + emergency_brakes(run, run_dir)
    columns = [f.replace("event_class", "class") for f in Event.__dataclass_fields__]
    table = pd.DataFrame([asdict(e) for e in events], columns=list(Event.__dataclass_fields__))
    return table.set_axis(columns, axis=1)


def count_table(events: pd.DataFrame, kind: str, scenarios: list[str], runs: int) -> str:
    """Markdown table of the ``kind`` events by class (rows) and scenario (columns)."""
    sub = events[events["kind"] == kind]
    counts = pd.crosstab(sub["class"], sub["scenario"]).reindex(index=list(CLASSES), columns=scenarios)
    counts = counts.fillna(0).astype(int)
    counts["all"] = counts.sum(axis=1)
    counts = counts[counts["all"] > 0] if not counts.empty else counts
    header = f"| {kind} ({runs} runs) | " + " | ".join(counts.columns) + " |"
    lines = [header, "|---" * (len(counts.columns) + 1) + "|"]
    lines += [f"| {name} | " + " | ".join(str(v) for v in row) + " |" for name, row in counts.iterrows()]
    total = counts.sum(axis=0)
    lines.append("| **total** | " + " | ".join(str(v) for v in total) + " |")
    return "\n".join(lines)


def summary_check(runs: list[Path], events: pd.DataFrame) -> str:
    """The events classed against the counts in the runs' ``summary.json`` (they should agree)."""
    totals = {"collision": 0, "emergency_brake": 0}
    for run in runs:
        summary = json.loads((run / "summary.json").read_text())
        totals["collision"] += int(summary.get("collisions", 0))
        totals["emergency_brake"] += int(summary.get("emergency_brakes", 0))
    classed = events["kind"].value_counts()
    return ", ".join(
        f"{kind}: {int(classed.get(kind, 0))} classed / {n} in summary.json" for kind, n in totals.items()
    )


def contact_line(events: pd.DataFrame) -> str:
    """Collider speeds at contact: how many were creeps below :data:`CREEP_SPEED_MPS`."""
    hits = events[events["kind"] == "collision"]
    if hits.empty:
        return "no collisions"
    v = hits["speed_mps"]
    creeps = int((hits["contact"] == "creep").sum())
    return (
        f"collider speed at contact {v.min():.2f}-{v.max():.2f} m/s (median {v.median():.2f}); "
        f"{creeps} of {len(hits)} below {CREEP_SPEED_MPS:g} m/s (creep into a nearly standing leader)"
    )


def report(batch_dir: Path, controller: str, out: Path | None) -> str:
    """Class one controller's runs and return its tables (Markdown); write the CSV when ``out`` is given."""
    runs = complete_runs(batch_dir, controller)
    events = classify(runs)
    scenarios = sorted({json.loads((r / "summary.json").read_text())["scenario"] for r in runs})
    parts = [f"## {controller}: {len(runs)} runs, {len(events)} events", summary_check(runs, events)]
    parts += [count_table(events, kind, scenarios, len(runs)) for kind in ("collision", "emergency_brake")]
    parts.append(contact_line(events))
    if out is not None:
        events.to_csv(out, index=False)
    return "\n\n".join(parts) + "\n"


def main() -> None:
    """Class the events of one controller's runs; write the CSV and print the tables."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("batch_dir", type=Path, help="batch folder (with runs/)")
    parser.add_argument("--controller", default="base", help="controller whose runs to read (default base)")
    parser.add_argument("--out", type=Path, help="CSV to write (default BATCH/CONTROLLER_safety.csv)")
    parser.add_argument(
        "--compare", nargs="*", default=[], metavar="CONTROLLER", help="also print these controllers' tables"
    )
    args = parser.parse_args()
    out = args.out or args.batch_dir / f"{args.controller}_safety.csv"
    others = [report(args.batch_dir, c, None) for c in args.compare]
    text = "\n".join([report(args.batch_dir, args.controller, out), *others])
    title = f"# Collisions and emergency brakes by class ({args.batch_dir.name}; scripts/base_safety.py)\n\n"
    out.with_suffix(".md").write_text(title + text)
    print(text)


if __name__ == "__main__":
    main()
