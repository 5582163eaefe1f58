"""CoMC on more than one lane against base and ALINEA: the tables of results/multilane.

Reads two batch folders: ``multilane`` (base, CoMC with courtesy changes, ALINEA) and
``multilane-no-courtesy`` (CoMC with ``[comc] courtesy = false``), on the same scenarios and seeds.
The single-lane result of the same per-lane demand (``2L-2C`` beside ``2C``) comes from the
paper batch's Table VI (results/paper/table6_delay.csv).
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from comc_sim.experiments.batch import RUNS_DIR
from comc_sim.experiments.report import aggregate, load_runs
from comc_sim.sim.lanes import changes_into_gaps, cycle_windows, followers_moved_left

NO_COURTESY = "comc-oracle-no-courtesy"
"""The controller's name in the tables for CoMC without courtesy changes."""

VARIANTS = ("base", NO_COURTESY, "comc-oracle", "alinea")
"""The four compared, in table order."""

LABELS = {
    "base": "base",
    NO_COURTESY: "CoMC, no courtesy",
    "comc-oracle": "CoMC, courtesy",
    "alinea": "ALINEA",
}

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
)
"""Figures averaged over the seeds (with a 95 % CI)."""

SUMS = (
    "collisions", "teleports", "emergency_brakes", "gap_intrusions", "sumo_gap_intrusions",
    "followers_moved_left", "courtesy_asked", "courtesy_moved", "courtesy_failed", "cycles", "merge_failures",
)  # fmt: skip
"""Counts added up over the seeds."""


def load_variants(with_courtesy: Path, without_courtesy: Path, em_after_mp_m: float) -> pd.DataFrame:
    """Every run of the two batches with its :func:`lane_checks`; CoMC without courtesy: :data:`NO_COURTESY`.

    ``em_after_mp_m``: d', where F's and the members' control ends.
    """
    parts = []
    for batch, rename in ((with_courtesy, {}), (without_courtesy, {"comc-oracle": NO_COURTESY})):
        runs = load_runs(batch)
        if runs.empty:
            continue
        checks = pd.DataFrame(
            [lane_checks(batch / RUNS_DIR / str(run), em_after_mp_m) for run in runs["run"]]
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
