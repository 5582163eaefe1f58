"""Serving the ramp near capacity: results/service-margin/ from the batch experiments/service-margin.toml.

.venv/bin/comc batch service-margin --jobs 2 --out runs/service-margin
.venv/bin/python scripts/service_margin_results.py runs/service-margin [--map results/map/map.csv]
    [--out results/service-margin]

Writes service.csv (per demand cell and comc-oracle variant: the margin used and the plan's n and
v_C, delays, the ramp's backlog at the end and whether it is served, cycles, late-merge gaps,
call-offs, merge failures, safety counts summed over the seeds, the change in overall delay against
the map's base), service.md (the same in Markdown) and fig_service.png (backlog and overall delay).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from comc_sim.experiments.map_table import BACKLOG_SHARE
from comc_sim.experiments.service_results import load_service_runs, service_table

PROFILE = "calibrated"
"""The map's profile the batch runs under (the scenarios' default)."""


def variant(margin: float, gap: bool) -> str:
    """A variant's label."""
    plan = f"plan +{100 * margin:.0f} %" if margin else "plan for the demand"
    return f"{plan}, {'late-merge gap' if gap else 'call-off'}"


def fmt(value: float, digits: int = 1) -> str:
    """A number for the Markdown table ("-" for NaN)."""
    return "-" if isinstance(value, float) and math.isnan(value) else f"{value:.{digits}f}"


def markdown(table: pd.DataFrame) -> str:
    """The table in Markdown, one row per cell and variant."""
    head = (
        "| main + ramp (veh/h) | variant | margin used | n | v_C (km/h) | overall (s) | mainline (s) "
        "| ramp (s) | change vs base | backlog at end | served | late-merge gaps | aborted | merge failures "
        "| collisions / teleports / EBs |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for _, r in table.iterrows():
        label = variant(r["service_margin"], r["late_merge_gap"])
        label += " (no plan: runs as base)" if math.isnan(r["plan_n"]) else ""
        lines.append(
            f"| {r['main_vph']:.0f} + {r['ramp_vph']:.0f} | {label} "
            f"| {fmt(100 * r['margin_used'], 0)} % | {fmt(r['plan_n'], 0)} | {fmt(r['plan_v_c_kmh'])} "
            f"| {fmt(r['overall_delay_s'])} | {fmt(r['mainline_delay_s'])} | {fmt(r['ramp_delay_s'])} "
            f"| {fmt(r.get('change_overall_pct', math.nan), 0)} % | {fmt(r['backlog_pct'])} % "
            f"| {'yes' if r['served'] else 'no'} | {r['late_merge_gaps']} | {r['cycles_aborted']} "
            f"| {r['merge_failures']} | {r['collisions']} / {r['teleports']} / {r['emergency_brakes']} |"
        )
    return "\n".join(lines) + "\n"


def figure(table: pd.DataFrame, out: Path) -> None:
    """Backlog at the end and overall delay per cell with a plan, the variants side by side, base marked."""
    planned = table[table["plan_n"].notna()]
    cells = planned[["main_vph", "ramp_vph"]].drop_duplicates().sort_values(["main_vph", "ramp_vph"])
    labels = [f"{m:.0f}+{r:.0f}" for m, r in cells.itertuples(index=False)]
    variants = planned[["service_margin", "late_merge_gap"]].drop_duplicates()
    variants = variants.sort_values(["service_margin", "late_merge_gap"])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    width = 0.8 / len(variants)
    for k, (margin, gap) in enumerate(variants.itertuples(index=False)):
        chosen = planned[(planned["service_margin"] == margin) & (planned["late_merge_gap"] == gap)]
        rows = cells.merge(chosen, how="left")
        xs = [i - 0.4 + (k + 0.5) * width for i in range(len(cells))]
        for ax, col in zip(axes, ("backlog_pct", "overall_delay_s"), strict=True):
            ax.bar(xs, rows[col], width, label=variant(margin, gap))
    if "base_overall_delay_s" in planned:
        base = cells.merge(
            planned.groupby(["main_vph", "ramp_vph"], as_index=False)["base_overall_delay_s"].first()
        )
        axes[1].scatter(range(len(cells)), base["base_overall_delay_s"], marker="_", s=400, color="black",
                        label="base (results/map)", zorder=3)  # fmt: skip
        axes[1].set_yscale("log")
        axes[1].legend(fontsize=7)
    axes[0].axhline(100 * BACKLOG_SHARE, color="black", linestyle="--", linewidth=0.8, label="5 % of demand")
    axes[0].set_ylabel("waiting to enter at the end (% of ramp demand)")
    axes[1].set_ylabel("overall delay (s/veh)")
    for ax in axes:
        ax.set_xticks(range(len(cells)), labels)
        ax.set_xlabel("mainline + ramp demand (veh/h)")
    axes[0].legend(fontsize=7)
    fig.suptitle(
        "comc-oracle near capacity, one lane (seeds 301-303 x 3600 s): plan margin and late-merge gap"
    )
    fig.savefig(out, dpi=150)
    plt.close(fig)


def main() -> None:
    """Read the batch, write the tables and the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("batch", type=Path)
    parser.add_argument("--map", type=Path, default=Path("results/map/map.csv"))
    parser.add_argument("--out", type=Path, default=Path("results/service-margin"))
    args = parser.parse_args()
    cells = pd.read_csv(args.map)
    table = service_table(load_service_runs(args.batch), cells[cells["behaviour"] == PROFILE])
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "service.csv", index=False)
    (args.out / "service.md").write_text(markdown(table))
    figure(table, args.out / "fig_service.png")
    print(markdown(table))


if __name__ == "__main__":
    main()
