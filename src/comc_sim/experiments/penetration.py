"""The penetration sweep: delays against the CAV share, per demand scenario and controller.

Pure functions over a batch's runs (:func:`comc_sim.experiments.report.load_runs`), whatever the
scenario files are called: runs are grouped by their demand (matched to Table IV's names) and ``cav_share``.
"""

from __future__ import annotations

import math

import pandas as pd

from comc_sim.controllers.names import PAPER_COMC
from comc_sim.experiments.stats import ci_halfwidth
from comc_sim.planner.inputs import load_paper

DELAYS = ("mainline_delay_s", "ramp_delay_s", "overall_delay_s")
"""The delays the sweep reports."""

SERVICE = "ramp_delay_p95_s"
"""The ramp's service the sweep holds against the operator's wait limit (mean over seeds of each run's
95th percentile, :func:`comc_sim.sim.metrics.ramp_service`)."""

COUNTS = ("ramp_over_wait_limit", "collisions", "collisions_near_control", "teleports", "emergency_brakes")
"""Sums over seeds: ramp vehicles beyond the wait limit, and the safety counts."""


def demand_name(main_vph: float, ramp_vph: float) -> str:
    """Table IV's name of a demand pair (e.g. 2C), or ``MAIN+RAMP`` for any other."""
    for row in load_paper().table4:
        if (row.demand.main_vph, row.demand.ramp_vph) == (main_vph, ramp_vph):
            return row.name
    return f"{main_vph:g}+{ramp_vph:g}"


def penetration_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Mean delays (95 % CI over seeds) and safety sums per demand, CAV share and controller."""
    runs = runs.assign(
        demand=[
            demand_name(float(m), float(r)) for m, r in zip(runs["main_vph"], runs["ramp_vph"], strict=True)
        ],
        cav_share=runs["cav_share"].astype(float) if "cav_share" in runs else 1.0,
    )
    rows = []
    for (demand, share, controller), group in runs.groupby(["demand", "cav_share", "controller"], sort=True):
        row: dict[str, object] = {
            "demand": demand,
            "cav_share": share,
            "controller": controller,
            "seeds": len(group),
        }
        for col in DELAYS:
            row[col] = float(group[col].astype(float).mean())
            row[f"{col}_ci95"] = ci_halfwidth(group[col])
        row[SERVICE] = float(group[SERVICE].astype(float).mean()) if SERVICE in group else math.nan
        for col in COUNTS:  # runs made before a count have none: NaN
            row[col] = int(group[col].sum()) if col in group and group[col].notna().all() else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def break_even(
    table: pd.DataFrame,
    controller: str = PAPER_COMC,
    measure: str = "overall_delay_s",
    wait_limit_s: float | None = None,
) -> dict[str, float]:
    """Per demand: the lowest CAV share from which ``controller`` beats base at every higher share.

    On ``measure``; with ``wait_limit_s`` a share counts only where the controller also serves the
    ramp within it (:data:`SERVICE` at most the limit). NaN where it does not even at the highest share.
    """
    out: dict[str, float] = {}
    for demand, group in table.groupby("demand"):
        by = group.pivot_table(index="cav_share", columns="controller", values=measure)
        if controller not in by or "base" not in by:
            continue
        wins = by[controller] < by["base"]
        if wait_limit_s is not None:
            mine = group[group["controller"] == controller].set_index("cav_share")[SERVICE]
            wins &= mine.reindex(wins.index) <= wait_limit_s
        wins = wins.sort_index(ascending=False)
        lowest = math.nan
        for share, win in zip(wins.index, wins.to_numpy(), strict=True):
            if not win:
                break
            lowest = float(share)
        out[str(demand)] = lowest
    return out


def from_share(share: float) -> str:
    """A break-even share (:func:`break_even`) in words."""
    return "never (not even at the highest share)" if math.isnan(share) else f"from {100 * share:.0f} % on"
