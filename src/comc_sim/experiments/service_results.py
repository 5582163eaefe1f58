"""Serving the ramp near capacity: comc-oracle's variants per demand cell, against the benefit map's base.

The variants are ``[comc] service_margin`` (the plan for the demand itself, or for more) and
``[comc] late_merge_gap`` (late mergers' cycles called off, or given a gap). Made from the runs of
``experiments/service-margin.toml`` by ``scripts/service_margin_results.py``. The base figures are the
map's cells (``results/map/map.csv``, the same seeds and horizon).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pandas as pd

from comc_sim.experiments.batch import RUNS_DIR
from comc_sim.experiments.map_table import BACKLOG_SHARE, backlog_pct

KEY = ["main_vph", "ramp_vph", "service_margin", "late_merge_gap"]
"""A row of the table: the demand cell and the variant (as asked; the margin used is a column)."""

SUMMED = (
    "collisions",
    "teleports",
    "emergency_brakes",
    "late_merge_gaps",
    "cycles_aborted",
    "merge_failures",
)
"""Counts summed over a row's seeds."""


def load_service_runs(batch_dir: Path) -> pd.DataFrame:
    """One row per run of the batch: its axes' values, seed and the summary's figures (the plan's n, v_C)."""
    rows = []
    for path in sorted((batch_dir / RUNS_DIR).glob("*/summary.json")):
        summary = json.loads(path.read_text())
        task = json.loads((path.parent / "task.json").read_text())
        axes = {str(key).rpartition(".")[2]: value for key, value in task.get("axes", [])}
        plan = summary.get("plan", {})
        rows.append(
            {
                **{k: v for k, v in summary.items() if not isinstance(v, dict | list)},
                "main_vph": float(axes["main_vph"]),
                "ramp_vph": float(axes["ramp_vph"]),
                "service_margin": float(axes.get("service_margin", 0.0)),  # as asked (the summary's: used)
                "late_merge_gap": bool(axes.get("late_merge_gap", False)),
                "seed": task["seed"],
                "margin_used": summary.get("service_margin", 0.0),
                "plan_n": plan.get("n", math.nan) if summary.get("comc_active") else math.nan,
                "plan_v_c_kmh": plan.get("v_c_kmh", math.nan) if summary.get("comc_active") else math.nan,
            }
        )
    return pd.DataFrame(rows)


def service_table(runs: pd.DataFrame, base: pd.DataFrame | None = None) -> pd.DataFrame:
    """Per cell and variant: delays, the ramp's service, the cycles and the safety counts.

    ``backlog_pct``: ramp vehicles still waiting to enter at the end, % of the ramp's demand (the
    map's measure; ``served`` when under :data:`BACKLOG_SHARE`). ``base``: the map's rows of one
    profile (``main_vph``, ``ramp_vph``, ``base_overall_delay_s``) for the change against base.
    """
    rows: list[dict[str, Any]] = []
    for key, group in runs.groupby(KEY, sort=True):
        backlog = backlog_pct(group)
        row: dict[str, Any] = dict(zip(KEY, key, strict=True))
        row |= {
            "seeds": len(group),
            "margin_used": float(group["margin_used"].mean()),
            "plan_n": float(group["plan_n"].mean()),
            "plan_v_c_kmh": float(group["plan_v_c_kmh"].mean()),
            "overall_delay_s": float(group["overall_delay_s"].mean()),
            "mainline_delay_s": float(group["mainline_delay_s"].mean()),
            "ramp_delay_s": float(group["ramp_delay_s"].mean()),
            "backlog_pct": backlog,
            "served": bool(backlog < 100.0 * BACKLOG_SHARE),
            "queue_at_end": float(group["ramp_queue_at_end"].mean()),
            "cycles": float(group["cycles"].mean()),
            **{col: int(group[col].sum()) for col in SUMMED},
        }
        rows.append(row)
    table = pd.DataFrame(rows)
    if base is not None and not table.empty:
        cells = base.set_index(["main_vph", "ramp_vph"])["base_overall_delay_s"]
        pairs = zip(table["main_vph"], table["ramp_vph"], strict=True)
        table["base_overall_delay_s"] = [cells.get((m, r), math.nan) for m, r in pairs]
        table["change_overall_pct"] = 100.0 * (table["overall_delay_s"] / table["base_overall_delay_s"] - 1.0)
    return table
