"""The run folder: the SUMO inputs of a run (``sumo.sumocfg``, detectors, ``config.json``) and its outputs.

``sumo.sumocfg`` replays the uncontrolled run with the plain ``sumo`` binary; the outputs are the
derived tables and ``summary.json``, written once when the run is over.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, cast
from xml.sax.saxutils import quoteattr

from comc_sim.controllers.base import Controller, ControlLoop
from comc_sim.corridor.network import ACC, MAIN_DOWN, MAIN_UP, RAMP, CorridorGeometry, lane_detector_id
from comc_sim.corridor.scenario import RunScenario
from comc_sim.sim import sumo_files, sumo_log

if TYPE_CHECKING:  # the table libraries load once SUMO runs (sumo_files)
    from comc_sim.sim import metrics, records

NET_FILE = "corridor.net.xml"
"""Network file name inside a run directory."""
ROUTES_FILE = sumo_files.ROUTES
"""Route (demand) file name inside a run directory."""
DETECTORS_FILE = "detectors.add.xml"
"""Detector definitions inside a run directory."""
CONTROL_LOOPS_FILE = "sumo_control_loops.xml"
"""Interval output of the loops a controller reads (ALINEA's occupancy)."""
CONFIG_FILE = "sumo.sumocfg"
"""The replayable SUMO configuration of a run."""

ENTRY_DETECTOR = sumo_files.ENTRY
"""Instant induction loops at the start of each stream's measured section."""
EXIT_DETECTOR = sumo_files.EXIT
"""Instant induction loop at the end of the measured section (shared by both streams)."""


def mainline_position(geometry: CorridorGeometry, dist_m: float, main_lane: int = 0) -> tuple[str, float]:
    """(lane id, lane position) of mainline lane ``main_lane`` at ``dist_m`` from the mainline entry."""
    x_m = dist_m - geometry.upstream_m
    if x_m < 0:
        return f"{MAIN_UP}_{main_lane}", dist_m
    if x_m < geometry.acc_lane_m:
        return f"{ACC}_{geometry.acc_lane_index(main_lane)}", x_m
    return f"{MAIN_DOWN}_{main_lane}", min(x_m - geometry.acc_lane_m, geometry.downstream_m)


def cross_section_distances_m(scenario: RunScenario) -> list[float]:
    """Mainline distances of the cross-section detectors."""
    run = scenario.run
    count = round((run.cross_section_to_m - run.cross_section_from_m) / run.cross_section_spacing_m)
    return [run.cross_section_from_m + i * run.cross_section_spacing_m for i in range(count + 1)]


def detectors_xml(
    scenario: RunScenario, geometry: CorridorGeometry, loops: tuple[ControlLoop, ...] = ()
) -> str:
    """Instant loops at the measured-section ends, E1 loops at the cross-sections and a controller's."""
    border = scenario.run.border_m
    lanes = range(geometry.main_lanes)
    lane_id = lane_detector_id
    lines = ["<additional>"]
    instant = [
        *((lane_id(ENTRY_DETECTOR["main"], k, len(lanes)), f"{MAIN_UP}_{k}", border) for k in lanes),
        (ENTRY_DETECTOR["ramp"], f"{RAMP}_0", border),
        *(
            (lane_id(EXIT_DETECTOR, k, len(lanes)), f"{MAIN_DOWN}_{k}", geometry.downstream_m - border)
            for k in lanes
        ),
    ]
    for det_id, lane, pos in instant:
        lines.append(
            f'    <instantInductionLoop id="{det_id}" lane="{lane}" pos="{pos:.3f}" '
            f'file="{sumo_files.PASSAGES}"/>'
        )
    period = scenario.run.cross_section_period_s
    for dist in cross_section_distances_m(scenario):
        for k in lanes:
            lane, pos = mainline_position(geometry, dist, k)
            lines.append(
                f'    <inductionLoop id="{lane_id(f"xs_{dist:.0f}", k, len(lanes))}" lane="{lane}" '
                f'pos="{pos:.3f}" period="{period:g}" file="{sumo_files.CROSS_SECTIONS}"/>'
            )
    for loop in loops:
        if loop.stream == "ramp":  # on the ramp edge (a controller with loops there has no meter)
            lane, pos = f"{RAMP}_0", geometry.ramp_m + loop.x_m
        else:
            lane, pos = mainline_position(geometry, geometry.upstream_m + loop.x_m, loop.lane)
        lines.append(
            f'    <inductionLoop id="{loop.loop_id}" lane="{lane}" pos="{pos:.3f}" '
            f'period="{loop.period_s:g}" file="{CONTROL_LOOPS_FILE}"/>'
        )
    lines.append("</additional>")
    return "\n".join(lines) + "\n"


def sumo_options(scenario: RunScenario, seed: int) -> dict[str, str]:
    """The SUMO options of a run (written to ``sumo.sumocfg``)."""
    s = scenario.sumo
    options = {
        "net-file": NET_FILE,
        "route-files": ROUTES_FILE,
        "additional-files": DETECTORS_FILE,
        "begin": "0",
        "end": f"{scenario.run.duration_s:g}",
        "step-length": f"{scenario.run.step_length_s:g}",
        "seed": str(seed),
        "collision.action": s.collision_action,
        "collision.mingap-factor": f"{s.collision_mingap_factor:g}",
        "collision.check-junctions": "true",
        "time-to-teleport": f"{s.time_to_teleport_s:g}",
        "tripinfo-output": sumo_files.TRIPINFO,
        "tripinfo-output.write-unfinished": "true",
        "device.emissions.probability": "1",  # every trip's fuel and CO2 in the tripinfo
        "emissions.volumetric-fuel": "true",  # fuel in ml (SUMO's own conversion), not mg
        "fcd-output": sumo_files.FCD,
        "device.fcd.period": f"{scenario.run.trajectory_period_s:g}",
        "fcd-output.attributes": "id,lane,pos,speed",
        "collision-output": sumo_files.COLLISIONS,
        "statistic-output": sumo_files.STATISTICS,
        "log": sumo_files.LOG,
        "no-step-log": "true",
        "duration-log.disable": "true",
    }
    if scenario.network.multilane:
        options["lanechange-output"] = sumo_files.LANE_CHANGES
    return options


def sumocfg_xml(options: dict[str, str]) -> str:
    """A SUMO configuration file holding ``options``."""
    lines = ["<configuration>"]
    lines.extend(f"    <{key} value={quoteattr(value)}/>" for key, value in options.items())
    lines.append("</configuration>")
    return "\n".join(lines) + "\n"


def write_sumo_inputs(
    out_dir: Path,
    scenario: RunScenario,
    seed: int,
    sumo_version: str,
    controller_name: str,
    loops: tuple[ControlLoop, ...] = (),
) -> Path:
    """Write detectors, ``sumo.sumocfg`` and ``config.json`` next to the net and routes; return the cfg."""
    (out_dir / DETECTORS_FILE).write_text(detectors_xml(scenario, scenario.network, loops))
    cfg = out_dir / CONFIG_FILE
    cfg.write_text(sumocfg_xml(sumo_options(scenario, seed)))
    config = {
        "scenario": scenario.resolved(),
        "seed": seed,
        "sumo_version": sumo_version,
        "controller": controller_name,
    }
    (out_dir / "config.json").write_text(json.dumps(config, indent=2) + "\n")
    return cfg


def _json_safe(value: object) -> object:
    """NaN -> None so ``summary.json`` is valid JSON."""
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def write_outputs(
    rec: records.RunRecords,
    controller: Controller,
    wall_start_s: float,
    extra: dict[str, object] | None = None,
) -> metrics.RunSummary:
    """Derive the tables and ``summary.json`` of a finished run into its directory; return the summary.

    ``extra`` adds run facts the records do not hold (the CAV share). ``wall_s`` in the summary is
    the wall time from ``wall_start_s`` (a ``time.perf_counter()``)
    to the summary, the derived tables included.
    """
    from comc_sim.sim import lanes, metrics, records

    out = rec.out_dir
    vehicles = metrics.vehicle_table(rec)
    vehicles.to_parquet(out / "vehicles.parquet", index=False)
    scenario = rec.scenario
    window_m = (scenario.run.trajectory_from_m, scenario.run.trajectory_to_m)
    records.write_trajectories(out / sumo_files.FCD, out / "trajectories.parquet", scenario.network, window_m)
    metrics.cross_section_speeds(rec).to_parquet(out / "cross_sections.parquet", index=False)
    metrics.collision_pairs(rec).to_csv(out / "collisions.csv", index=False)
    if scenario.network.multilane:  # a one-lane run's folder stays as it was
        rec.lane_cross_sections.to_parquet(out / "lane_cross_sections.parquet", index=False)
        rec.lane_changes.to_parquet(out / "lane_changes.parquet", index=False)
    for name, table in controller.tables().items():
        table.to_parquet(out / f"{name}.parquet", index=False)
    result: dict[str, object] = dict(metrics.summary(rec, vehicles))
    result.update(lanes.lane_summary(rec))
    result.update(extra or {})
    result.update(controller.summary())
    result["sumo_warnings"] = sumo_log.count_warnings(out / sumo_files.LOG)
    result["wall_s"] = round(time.perf_counter() - wall_start_s, 3)
    (out / "summary.json").write_text(
        json.dumps({k: _json_safe(v) for k, v in result.items()}, indent=2) + "\n"
    )
    return cast(metrics.RunSummary, result)
