"""CoMC against the per-vehicle strategies, base and ALINEA: the tables of results/strategies.

Reads the runs of one or more batches (``experiments/strategies.toml`` and the others of the
strategies step): every strategy in the six paper scenarios, the same seeds; a run made with a
batch axis is a scenario of its own (``peak-compare_with=base``, as the batch report labels it).
Pure pandas over the runs' summaries (and, for adaptive CoMC, its plan trace and ``sumo.log``, to
tell the emergency brakes while CoMC ran from those while its off mode did).
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from comc_sim.experiments.adaptive_results import brakes_by_mode
from comc_sim.experiments.batch import RUNS_DIR
from comc_sim.experiments.report import aggregate, load_runs

STRATEGIES = ("base", "alinea", "fifo-optimal", "virtual-platoon", "comc-oracle", "comc")
"""The strategies compared, in table order."""

LABELS = {
    "base": "base",
    "alinea": "ALINEA",
    "fifo-optimal": "FIFO-optimal",
    "virtual-platoon": "virtual platoon",
    "comc-oracle": "CoMC (paper)",
    "comc": "adaptive CoMC",
}

MEANS = (
    "mainline_delay_s",
    "ramp_delay_s",
    "overall_delay_s",
    "throughput_vph",
    "overall_fuel_l_per_100km",
    "overall_co2_g_per_km",
    "insertion_backlog",
    "adaptive_active_s",
)
"""Figures averaged over the seeds (with a 95 % CI)."""

SUMS = (
    "collisions", "teleports", "emergency_brakes", "emergency_brakes_comc_on", "emergency_brakes_comc_off",
    "sequence_late_merges", "sequenced",
)  # fmt: skip
"""Counts added up over the seeds."""

ACTIVE_MODES = ("active", "handing_back")
"""Adaptive CoMC's plan-trace modes in which CoMC runs (its cycles finish while it hands back)."""


def load_strategy_runs(batch: Path) -> pd.DataFrame:
    """Every completed run of the batch; adaptive runs with their brakes split by CoMC on and off."""
    runs = load_runs(batch)
    if runs.empty:
        return runs
    on: list[float] = []
    off: list[float] = []
    for _, run in runs.iterrows():
        run_dir = batch / RUNS_DIR / str(run["run"])
        if run["controller"] == "comc" and (run_dir / "plan_trace.parquet").is_file():
            modes = brakes_by_mode(run_dir)
            on.append(sum(n for mode, n in modes.items() if mode in ACTIVE_MODES))
            off.append(sum(n for mode, n in modes.items() if mode not in ACTIVE_MODES))
        else:
            on.append(math.nan)
            off.append(math.nan)
    runs["emergency_brakes_comc_on"], runs["emergency_brakes_comc_off"] = on, off
    return runs


def comparison_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per scenario and strategy: the means with their CI, the summed counts, the rank by overall delay."""
    present = [c for c in MEANS if c in runs]
    table = aggregate(runs, present)
    for col in SUMS:
        if col in runs:
            sums = runs.groupby(["scenario", "controller"])[col].sum(min_count=1)
            keys = zip(table["scenario"], table["controller"], strict=True)
            table[col] = [sums.get(key, math.nan) for key in keys]
    table["order"] = table["controller"].map({c: k for k, c in enumerate(STRATEGIES)})
    table = table.sort_values(["scenario", "order"]).drop(columns="order").reset_index(drop=True)
    best = table.groupby("scenario")["overall_delay_s"].transform("min")
    table["overall_vs_best_pct"] = 100.0 * (table["overall_delay_s"] / best - 1.0)
    table["rank"] = table.groupby("scenario")["overall_delay_s"].rank(method="min").astype(int)
    return table


def best_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per scenario: the least overall delay's strategy, and the best flow-level and per-vehicle ones."""
    rows = []
    for scenario, group in table.groupby("scenario", sort=True):
        by = group.set_index("controller")["overall_delay_s"]
        flow = by.reindex(["comc-oracle", "comc"]).dropna()
        vehicle = by.reindex(["fifo-optimal", "virtual-platoon"]).dropna()
        rows.append(
            {
                "scenario": scenario,
                "best": by.idxmin(),
                "best_overall_delay_s": by.min(),
                "best_flow_level": flow.idxmin() if not flow.empty else "",
                "flow_level_delay_s": flow.min() if not flow.empty else math.nan,
                "best_per_vehicle": vehicle.idxmin() if not vehicle.empty else "",
                "per_vehicle_delay_s": vehicle.min() if not vehicle.empty else math.nan,
            }
        )
    return pd.DataFrame(rows)
