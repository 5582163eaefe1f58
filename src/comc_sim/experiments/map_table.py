"""The benefit map's table: one row per profile, CoMC variant and cell, its marks and map.md.

Made from the runs by :func:`comc_sim.experiments.benefit_map.run_map`.
"""

from __future__ import annotations

import math
from typing import Any

import pandas as pd

from comc_sim.controllers.names import PAPER_COMC
from comc_sim.planner.plan import STORAGE_BINDING, Plan

STALL_SERVED_SHARE = 0.5
"""CoMC "stalls" in a cell when fewer than this share of the demanded ramp vehicles complete the
section: the means then describe the mainline alone and the change in overall delay is no benefit
(seen, before constraint f, where the plan's n exceeded the places the ramp queue has between S and
the ramp entry)."""

BACKLOG_SHARE = 0.05
"""A cell's ramp is served when the ramp vehicles still waiting to enter at the end
(``insertion_backlog_ramp``) are under this share of its demand; more is marked ``q``."""


def aggregate_map(runs: pd.DataFrame, v_o_kmh: float, v_crit_kmh: float) -> pd.DataFrame:
    """One row per profile and cell from run rows (behaviour, controller, seed, main_vph, ramp_vph, ...).

    Needs per run: ``overall_delay_s``, ``mainline_delay_s``, ``ramp_delay_s``,
    ``mainline_section_travel_time_s``, ``mainline_ideal_time_s``, ``throughput_vph``, the safety
    counts, and for CoMC ``comc_active``. Only seeds run by both controllers are compared.
    """
    rows = []
    for (behaviour, main, ramp), cell in runs.groupby(["behaviour", "main_vph", "ramp_vph"], sort=True):
        base = cell[cell["controller"] == "base"].set_index("seed")
        comc = cell[cell["controller"] == PAPER_COMC].set_index("seed")
        seeds = sorted(set(base.index) & set(comc.index))
        if not seeds:
            continue
        base, comc = base.loc[seeds], comc.loc[seeds]
        b_overall, c_overall = float(base["overall_delay_s"].mean()), float(comc["overall_delay_s"].mean())
        ideal = float(base["mainline_ideal_time_s"].mean())
        speed_kmh = v_o_kmh * ideal / float(base["mainline_section_travel_time_s"].mean())
        row: dict[str, Any] = {
            "behaviour": behaviour,
            "main_vph": float(main),  # type: ignore[arg-type]
            "ramp_vph": float(ramp),  # type: ignore[arg-type]
            "seeds": len(seeds),
            "base_mainline_delay_s": float(base["mainline_delay_s"].mean()),
            "base_ramp_delay_s": float(base["ramp_delay_s"].mean()),
            "base_overall_delay_s": b_overall,
            "comc_mainline_delay_s": float(comc["mainline_delay_s"].mean()),
            "comc_ramp_delay_s": float(comc["ramp_delay_s"].mean()),
            "comc_overall_delay_s": c_overall,
            "change_overall_delay_s": c_overall - b_overall,
            "change_overall_delay_pct": 100.0 * (c_overall - b_overall) / b_overall
            if b_overall
            else math.nan,
            "base_mainline_speed_kmh": speed_kmh,
            "base_breakdown": bool(speed_kmh < v_crit_kmh),
            "base_throughput_vph": float(base["throughput_vph"].mean()),
            "comc_throughput_vph": float(comc["throughput_vph"].mean()),
            "plan_feasible": bool(comc["comc_active"].astype(bool).all()),
            "comc_ramp_served": _served(comc),
            "base_ramp_served": _served(base),
            "comc_stalls": bool(_served(comc) < STALL_SERVED_SHARE),
            "base_ramp_backlog_pct": backlog_pct(base),
            "comc_ramp_backlog_pct": backlog_pct(comc),
        }
        for who, frame in (("base", base), ("comc", comc)):  # the column prefix of map.csv
            for col in ("collisions", "teleports", "emergency_brakes"):
                row[f"{who}_{col}"] = int(frame[col].sum())
        rows.append(row)
    return pd.DataFrame(rows)


def _served(runs: pd.DataFrame) -> float:
    """Share of the demanded ramp vehicles that completed the measured section (over the seeds)."""
    demanded = float(runs["vehicles_demanded_ramp"].sum())
    return float(runs["vehicles_completed_ramp"].sum()) / demanded if demanded else math.nan


def backlog_pct(runs: pd.DataFrame) -> float:
    """Ramp vehicles waiting to enter at the end, % of its demand (NaN for runs made before the count)."""
    demanded = float(runs["vehicles_demanded_ramp"].sum())
    if "insertion_backlog_ramp" not in runs or runs["insertion_backlog_ramp"].isna().any() or not demanded:
        return math.nan
    return 100.0 * float(runs["insertion_backlog_ramp"].sum()) / demanded


def storage_mark(plan: Plan, reason: str = "") -> str:
    """How constraint f, the ramp's storage, shapes a cell's plan: "binds", "no plan" or "".

    ``reason``, if given, says why no plan is feasible in place of ``plan.reason``: on more lanes
    the multi-lane plan's own, which names f where no courtesy flow leaves a plan the ramp holds
    (the merge plan's reason names only the last courtesy flow tried).
    """
    if plan.feasible:
        return "binds" if STORAGE_BINDING in plan.binding else ""
    return "no plan" if "constraint f" in (reason or plan.reason) else ""


def cell_marks(r: pd.Series) -> str:
    """A cell's marks in map.md (:func:`map_markdown`)."""
    marks = ("b" if r["base_breakdown"] else "") + ("" if r["plan_feasible"] else "i")
    marks += "f" if r.get("storage", "") else ""
    marks += "s" if r["comc_stalls"] else ""
    return marks + ("q" if r["comc_ramp_backlog_pct"] >= 100.0 * BACKLOG_SHARE else "")


def map_markdown(table: pd.DataFrame, seeds: tuple[int, ...], duration_s: float) -> str:
    """Per profile and CoMC variant, the change in overall delay (%) as a grid (marks: :func:`cell_marks`)."""
    parts = [
        "# Benefit map: change in overall delay with CoMC against base (%)",
        "",
        f"Seeds {list(seeds)}, {duration_s:g} s each, base and CoMC on the same seeds; delay = "
        "section + insertion wait. Marks: `b` base breaks down (mean mainline section speed < v_crit), "
        "`i` no feasible plan, or one the corridor cannot hold (CoMC runs as base), `f` the ramp's "
        "storage (constraint f) binds or leaves no plan, `s` CoMC stalls "
        f"(under {STALL_SERVED_SHARE:.0%} of the ramp demand completes the section: no benefit), `q` "
        f"CoMC leaves {BACKLOG_SHARE:.0%} or more of the ramp demand waiting to enter at the end.",
    ]
    for panel, frame in table.groupby("panel", sort=True):
        ramps = sorted(frame["ramp_vph"].unique(), reverse=True)
        mains = sorted(frame["main_vph"].unique())
        parts += [
            "",
            f"## {panel}",
            "",
            "| ramp \\ main | " + " | ".join(f"{m:.0f}" for m in mains) + " |",
        ]
        parts.append("|---|" + "---|" * len(mains))
        by = {(r["main_vph"], r["ramp_vph"]): r for _, r in frame.iterrows()}
        for ramp in ramps:
            cells = []
            for main in mains:
                r = by.get((main, ramp))
                if r is None:
                    cells.append("")
                    continue
                marks = cell_marks(r)
                cells.append(f"{r['change_overall_delay_pct']:+.0f}{' ' + marks if marks else ''}")
            parts.append(f"| {ramp:.0f} | " + " | ".join(cells) + " |")
    return "\n".join(parts) + "\n"
