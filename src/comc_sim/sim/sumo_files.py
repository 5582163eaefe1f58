"""The names of SUMO's files and detectors in a run folder, without the libraries that read them.

:mod:`comc_sim.sim.run_folder` writes the configuration that names them before SUMO starts, and
:mod:`comc_sim.sim.records` and :mod:`comc_sim.sim.metrics` (pandas, pyarrow) read them back after the run:
kept apart, a run can start SUMO before it has imported the table libraries.
"""

from __future__ import annotations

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
LANE_CHANGES = "sumo_lanechanges.xml"
"""SUMO lane-change output (every change with its reason; written on a multi-lane freeway)."""
LOG = "sumo.log"
"""SUMO's message log."""
ROUTES = "routes.rou.xml"
"""The run's demand."""

ENTRY = {"main": "entry_main", "ramp": "entry_ramp"}
"""Instant induction loop at the start of each stream's measured section."""
EXIT = "exit"
"""Instant induction loop at the end of the measured section (shared by both streams)."""
