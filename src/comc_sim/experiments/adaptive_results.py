"""Adaptive CoMC's figures from batch folders: delays by controller, the estimator's error, step following.

Pure functions over run folders (``plan_trace.parquet``, ``summary.json``, ``sumo.log``) and the
demand a run was made from (:func:`comc_sim.corridor.demand.arrivals`, deterministic per seed).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd

from comc_sim.corridor.demand import arrivals
from comc_sim.corridor.scenario import load_scenario
from comc_sim.experiments.report import load_runs
from comc_sim.experiments.stats import ci_halfwidth

WINDOW_S = 300.0
"""The estimator's evaluation windows: 5 minutes, not overlapping."""

LOOP_LAG_S = {"main": 15.0, "ramp": 1.0}
"""Travel time from the entry to the estimator's loop (500 m at 120 km/h; 10 m on the ramp)."""

MEASURES = ("overall_delay_s", "mainline_delay_s", "ramp_delay_s", "throughput_vph")
"""Means (with 95 % CI) in the delay table."""

SAFETY = ("collisions", "teleports", "emergency_brakes")
"""Counts summed over the seeds."""


def task_controller(batch_dir: str, run: str) -> str:
    """The controller a batch ran a run with (its ``task.json``)."""
    task = json.loads((Path(batch_dir) / "runs" / run / "task.json").read_text())
    return str(task["controller"])


def delay_table(batch_dirs: list[Path]) -> pd.DataFrame:
    """Mean and 95 % CI of :data:`MEASURES`, and :data:`SAFETY` sums, per batch, scenario and controller."""
    runs = pd.concat(
        [load_runs(d).assign(batch=str(d)) for d in batch_dirs if d.exists()], ignore_index=True
    )
    # the batch's controller name, not summary.json's (which named the paper's CoMC "comc" before)
    runs["controller"] = [task_controller(d, run) for d, run in zip(runs["batch"], runs["run"], strict=True)]
    rows = []
    for (batch, scenario, controller), group in runs.groupby(["batch", "scenario", "controller"], sort=False):
        row: dict[str, object] = {"batch": Path(str(batch)).name, "scenario": scenario}
        row.update(controller=controller, seeds=len(group))
        for m in MEASURES:
            row[m] = float(group[m].astype(float).mean())
            row[f"{m}_ci95"] = ci_halfwidth(group[m])
        for m in SAFETY:
            row[m] = int(group[m].sum())
        row.update(ramp_service(group))
        rows.append(row)
    return pd.DataFrame(rows)


def ramp_service(group: pd.DataFrame) -> dict[str, float]:
    """The largest share of the ramp's demand a group's runs left waiting to enter at the end (%).

    NaN where the runs did not measure it (``insertion_backlog_ramp``).
    """
    backlog = group.get("insertion_backlog_ramp")
    demanded = group.get("vehicles_demanded_ramp")
    if backlog is None or demanded is None or not backlog.notna().any():
        return {"ramp_backlog_max_pct": math.nan}
    return {"ramp_backlog_max_pct": float((100.0 * backlog.astype(float) / demanded.astype(float)).max())}


def window_errors(run_dir: Path, scenario_name: str, seed: int) -> pd.DataFrame:
    """The estimates at the end of every 5-minute window against the demand in that window.

    ``*_nominal_vph``: the scenario's demanded rate; ``*_counted_vph``: the vehicles demanded in the
    window (shifted by the travel time to the loop), the flow the loop could at best have counted.
    """
    trace = pd.read_parquet(run_dir / "plan_trace.parquet")
    scenario = load_scenario(scenario_name)
    demand = arrivals(scenario.with_duration(float(trace["t_s"].max()) + 1.0), seed)
    rows = []
    for t_end in np.arange(2 * WINDOW_S, trace["t_s"].max() + 1.0, WINDOW_S):
        at = trace[np.isclose(trace["t_s"], t_end + 0.5)]
        if at.empty:
            continue
        row: dict[str, float] = {"t_s": float(t_end)}
        for stream in ("main", "ramp"):
            lag = LOOP_LAG_S[stream]
            counted = sum(
                a.stream == stream and t_end - WINDOW_S - lag <= a.depart_s < t_end - lag for a in demand
            )
            row[f"{stream}_est_vph"] = float(at[f"{stream}_est_vph"].iloc[0])
            row[f"{stream}_nominal_vph"] = float(at[f"{stream}_demand_vph"].iloc[0])  # mean over the window
            row[f"{stream}_counted_vph"] = counted * 3600.0 / WINDOW_S
        rows.append(row)
    return pd.DataFrame(rows)


def mae_pct(errors: pd.DataFrame, stream: str, against: str) -> float:
    """Mean absolute error of the estimates, % of the demanded flow (``against``: nominal or counted)."""
    ref = errors[f"{stream}_{against}_vph"]
    return float((100.0 * (errors[f"{stream}_est_vph"] - ref).abs() / ref).mean())


def follow_times(
    trace: pd.DataFrame, stream: str, steps: list[tuple[float, float]], tol: float
) -> list[float]:
    """Per demand step (time, new flow): how long until the plan's input is within ``tol`` of it (s)."""
    out = []
    for t_step, flow in steps:
        after = trace[trace["t_s"] >= t_step]
        near = after[(after[f"plan_{stream}_vph"] - flow).abs() <= tol * flow]
        out.append(float(near["t_s"].iloc[0] - t_step) if not near.empty else math.inf)
    return out


EMERGENCY = re.compile(r"performs emergency braking.*time=([0-9]+(?:\.[0-9]+)?)")
"""An emergency brake in ``sumo.log``."""


def mode_at(trace: pd.DataFrame, t_s: float) -> str:
    """What an adaptive controller was doing at ``t_s``: its plan trace's last mode by then, else inactive."""
    before = trace[trace["t_s"] <= t_s]
    return str(before["mode"].iloc[-1]) if not before.empty else "inactive"


def brakes_by_mode(run_dir: Path) -> dict[str, int]:
    """Emergency brakes of an adaptive run by what the controller was doing then (from its trace)."""
    trace = pd.read_parquet(run_dir / "plan_trace.parquet")
    log = (run_dir / "sumo.log").read_text(errors="replace") if (run_dir / "sumo.log").exists() else ""
    out: dict[str, int] = {}
    for match in EMERGENCY.finditer(log):
        mode = mode_at(trace, float(match.group(1)))
        out[mode] = out.get(mode, 0) + 1
    return out
