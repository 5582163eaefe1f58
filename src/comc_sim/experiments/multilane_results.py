"""CoMC on more than one lane against base and ALINEA: the tables of results/multilane.

Reads the batch folders of :data:`BATCHES`: ``multilane`` (base, CoMC with courtesy changes, ALINEA),
``multilane-no-courtesy`` (CoMC with ``[comc] courtesy = false``), ``multilane-adaptive`` (the adaptive
``comc``), ``multilane-adaptive-on`` (the same with its activation rule set to run CoMC
throughout) and ``multilane-adaptive-warm`` (the same started on, ``[adaptive] warm_start``), on the
same scenarios and seeds.
The single-lane result of the same per-lane demand (``2L-2C`` beside ``2C``) comes from the
paper batch's Table VI (results/paper/table6_delay.csv).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from comc_sim.experiments.adaptive_results import brakes_by_mode, mode_at
from comc_sim.experiments.batch import RUNS_DIR
from comc_sim.experiments.report import aggregate, load_runs
from comc_sim.sim.lanes import changes_into_gaps, cycle_windows, followers_moved_left

NO_COURTESY = "comc-oracle-no-courtesy"
"""The controller's name in the tables for CoMC without courtesy changes."""

ADAPTIVE_ON = "comc-always-on"
"""The controller's name in the tables for the adaptive ``comc`` with CoMC on throughout."""

ADAPTIVE_WARM = "comc-warm-start"
"""The controller's name in the tables for the adaptive ``comc`` started on (``[adaptive] warm_start``)."""

VARIANTS = ("base", NO_COURTESY, "comc-oracle", "comc", ADAPTIVE_WARM, ADAPTIVE_ON, "alinea")
"""The variants compared, in table order."""

LABELS = {
    "base": "base",
    NO_COURTESY: "CoMC, no courtesy",
    "comc-oracle": "CoMC, courtesy",
    "comc": "adaptive CoMC",
    ADAPTIVE_WARM: "adaptive CoMC, warm start",
    ADAPTIVE_ON: "adaptive CoMC, always on",
    "alinea": "ALINEA",
}

BATCHES: tuple[tuple[str, dict[str, str]], ...] = (
    ("multilane", {}),
    ("multilane-no-courtesy", {"comc-oracle": NO_COURTESY}),
    ("multilane-adaptive", {}),
    ("multilane-adaptive-on", {"comc": ADAPTIVE_ON}),
    ("multilane-adaptive-warm", {"comc": ADAPTIVE_WARM}),
)
"""The batch folders read, each with the renaming of its controllers in the tables."""

DELAYS = ("mainline_delay_s", "ramp_delay_s", "overall_delay_s")
MEANS = (
    *DELAYS,
    "throughput_vph",
    "lane0_flow_merge_vph",
    "merge_lane_share_merge",
    "main_moved_left_before_merge_share",
    "lane_changes_per_vehicle",
    "courtesy_moved_vph",
    "insertion_backlog",
    "adaptive_active_s",
)
"""Figures averaged over the seeds (with a 95 % CI)."""

SUMS = (
    "collisions", "teleports", "emergency_brakes", "collisions_comc_on", "emergency_brakes_comc_on",
    "gap_intrusions", "sumo_gap_intrusions",
    "followers_moved_left", "courtesy_asked", "courtesy_moved", "courtesy_failed", "cycles", "merge_failures",
)  # fmt: skip
"""Counts added up over the seeds."""


def load_variants(batches: Sequence[tuple[Path, dict[str, str]]], em_after_mp_m: float) -> pd.DataFrame:
    """Every run of ``batches`` (folder, renaming of its controllers) with its :func:`lane_checks`.

    ``em_after_mp_m``: d', where F's and the members' control ends. A folder that is not there
    adds nothing.
    """
    parts = []
    for batch, rename in batches:
        if not (batch / RUNS_DIR).is_dir():
            continue
        runs = load_runs(batch)
        if runs.empty:
            continue
        checks = pd.DataFrame(
            [_checks(batch / RUNS_DIR / str(run), em_after_mp_m) for run in runs["run"]]
        )
        parts.append(pd.concat([runs.assign(controller=runs["controller"].replace(rename)), checks], axis=1))
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def lane_checks(run_dir: Path, em_after_mp_m: float) -> dict[str, float]:
    """From SUMO's own lane changes of a CoMC run: changes into the protected gaps, followers moving left.

    (:func:`comc_sim.sim.lanes.changes_into_gaps`, :func:`~comc_sim.sim.lanes.followers_moved_left`;
    NaN for a run without CoMC cycles.)
    """
    cycles = run_dir / "cycles.parquet"
    if not cycles.exists() or not (run_dir / "lane_changes.parquet").exists():
        return {"sumo_gap_intrusions": math.nan, "followers_moved_left": math.nan}
    changes = pd.read_parquet(run_dir / "lane_changes.parquet")
    windows = cycle_windows(
        pd.read_parquet(run_dir / "trajectories.parquet"), pd.read_parquet(cycles), em_after_mp_m
    )
    return {
        "sumo_gap_intrusions": float(len(changes_into_gaps(changes, windows, em_after_mp_m))),
        "followers_moved_left": float(len(followers_moved_left(changes, windows))),
    }


def _checks(run_dir: Path, em_after_mp_m: float) -> dict[str, float]:
    """:func:`lane_checks` and :func:`while_on` of one run."""
    return lane_checks(run_dir, em_after_mp_m) | while_on(run_dir)


def while_on(run_dir: Path) -> dict[str, float]:
    """An adaptive run's collisions and emergency brakes while CoMC ran (active or handing back).

    The others happened while merging was SUMO's own (CoMC off, before its first switch-on too).
    NaN for a run without a plan trace (no adaptive controller).
    """
    trace_path = run_dir / "plan_trace.parquet"
    if not trace_path.exists():
        return {"collisions_comc_on": math.nan, "emergency_brakes_comc_on": math.nan}
    trace = pd.read_parquet(trace_path)
    brakes = brakes_by_mode(run_dir)
    path = run_dir / "collisions.csv"
    times = pd.read_csv(path)["time_s"].tolist() if path.exists() else []
    on = sum(mode_at(trace, float(t)) != "inactive" for t in times)
    return {
        "collisions_comc_on": float(on),
        "emergency_brakes_comc_on": float(sum(n for mode, n in brakes.items() if mode != "inactive")),
    }


def one_lane_scenario(scenario: str) -> str:
    """The single-lane scenario of the same per-lane demand: ``2L-2C`` -> ``2C`` (D has none)."""
    return scenario.split("-", 1)[1] if "-" in scenario else scenario


def comparison_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per scenario and variant: the means with their CIs, and the summed counts."""
    present = [c for c in MEANS if c in runs]
    agg = aggregate(runs, present)
    counted = [c for c in SUMS if c in runs]
    sums = runs.groupby(["scenario", "controller"])[counted].sum(min_count=1).reset_index()
    table = agg.merge(sums, on=["scenario", "controller"], how="left")
    table["order"] = table["controller"].map({v: i for i, v in enumerate(VARIANTS)})
    return table.sort_values(["scenario", "order"], ignore_index=True).drop(columns="order")


def change_table(table: pd.DataFrame, one_lane: pd.DataFrame | None = None) -> pd.DataFrame:
    """Each variant's delay change against base (%), per scenario and stream, beside one lane's CoMC.

    ``one_lane``: the paper batch's Table VI (scenario, controller, *_delay_s); its CoMC change for
    the same per-lane demand goes in ``one_lane_change_pct`` (NaN where it has none).
    """
    rows = []
    for scenario, group in table.groupby("scenario", sort=True):
        base = group[group["controller"] == "base"]
        if base.empty:
            continue
        one = one_lane_scenario(str(scenario))
        for row in group[group["controller"] != "base"].itertuples():
            for measure in DELAYS:
                ref = float(base[measure].iloc[0])
                value = float(getattr(row, measure))
                rows.append(
                    {
                        "scenario": scenario,
                        "controller": row.controller,
                        "stream": measure.removesuffix("_delay_s"),
                        "base_s": ref,
                        "value_s": value,
                        "change_pct": 100.0 * (value - ref) / ref if ref > 0 else math.nan,
                        "one_lane_scenario": one,
                        "one_lane_change_pct": _one_lane_change(one_lane, one, measure),
                    }
                )
    return pd.DataFrame(rows)


def _one_lane_change(one_lane: pd.DataFrame | None, scenario: str, measure: str) -> float:
    """One lane's CoMC change against its base (%), NaN where the table has no such scenario."""
    if one_lane is None:
        return math.nan
    at = one_lane[one_lane["scenario"] == scenario]
    by = dict(zip(at["controller"], at[measure].astype(float), strict=True))
    if "base" not in by or "comc-oracle" not in by:
        return math.nan
    ref = by["base"]
    return 100.0 * (by["comc-oracle"] - ref) / ref if ref > 0 else math.nan
