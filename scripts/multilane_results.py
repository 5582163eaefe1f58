"""CoMC on more than one lane: results/multilane/ (tables, figures) from the multi-lane batches.

.venv/bin/comc batch multilane --jobs 2 --out runs/multilane
.venv/bin/comc batch multilane-no-courtesy --jobs 2 --out runs/multilane-no-courtesy
.venv/bin/comc batch multilane-adaptive --jobs 2 --out runs/multilane-adaptive
.venv/bin/comc batch multilane-adaptive-on --jobs 2 --out runs/multilane-adaptive-on
.venv/bin/comc batch multilane-adaptive-warm --jobs 2 --out runs/multilane-adaptive-warm
.venv/bin/python scripts/multilane_results.py [--runs runs] [--out results/multilane]

Writes comparison.csv (per scenario and variant: delays with their 95 % CI, throughput, lane figures,
summed safety counts), changes.csv and fig_changes.png (delay change against base, beside the
single-lane CoMC of the same per-lane demand from results/paper/table6_delay.csv), lane contours of
seed 1 (lane_contours_<scenario>_<variant>.png) and multilane.md, the tables in Markdown.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd

from comc_sim.corridor.scenario import load_scenario
from comc_sim.experiments.multilane_results import (
    BATCHES,
    LABELS,
    VARIANTS,
    change_table,
    comparison_table,
    load_variants,
)
from comc_sim.plots.multilane import plot_multilane_changes
from comc_sim.plots.runs import plot_lane_contours

CONTOUR_SCENARIOS = ("2L-2C", "3L-2C")
"""Scenarios whose seed-1 runs get lane contours."""


def fmt(value: float, ci: float = math.nan, digits: int = 1) -> str:
    if not math.isfinite(value):
        return "-"
    return f"{value:.{digits}f}" if not math.isfinite(ci) else f"{value:.{digits}f} ± {ci:.{digits}f}"


def markdown(table: pd.DataFrame, changes: pd.DataFrame) -> str:
    lines = [
        "# CoMC on more than one lane: base, CoMC without and with courtesy changes, adaptive CoMC, ALINEA",
        "",
        "Means over the seeds with 95 % CIs; counts summed over the seeds (docs/multilane.md). For the",
        "adaptive CoMC, the collisions and emergency brakes while CoMC ran are in brackets (the others",
        "came while merging was SUMO's own, CoMC off).",
        "",
        "| scenario | variant | seeds | mainline delay (s) | ramp delay (s) | overall delay (s) | "
        "throughput (veh/h) | merge-lane flow at -200 m (veh/h) | courtesy moves (veh/h) | "
        "collisions / teleports / emergency brakes | gap intrusions (controller / SUMO) | "
        "followers moved left |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table.itertuples():
        lines.append(
            f"| {r.scenario} | {LABELS.get(str(r.controller), r.controller)} | {r.seeds} "
            f"| {fmt(r.mainline_delay_s, r.mainline_delay_s_ci95)} "
            f"| {fmt(r.ramp_delay_s, r.ramp_delay_s_ci95)} "
            f"| {fmt(r.overall_delay_s, r.overall_delay_s_ci95)} | {fmt(r.throughput_vph, digits=0)} "
            f"| {fmt(r.lane0_flow_merge_vph, digits=0)} "
            f"| {fmt(getattr(r, 'courtesy_moved_vph', math.nan), digits=0)} "
            f"| {int(r.collisions)} / {int(r.teleports)} / {int(r.emergency_brakes)}{_while_on(r)} "
            f"| {_count(getattr(r, 'gap_intrusions', math.nan))} "
            f"/ {_count(getattr(r, 'sumo_gap_intrusions', math.nan))} "
            f"| {_count(getattr(r, 'followers_moved_left', math.nan))} |"
        )
    lines += [
        "",
        "## Delay change against base (%)",
        "",
        "Beside it, CoMC's change on one lane at the same per-lane demand (results/paper).",
        "",
        "| scenario | variant | mainline | ramp | overall | one lane, overall |",
        "|---|---|---|---|---|---|",
    ]
    for (scenario, controller), g in changes.groupby(["scenario", "controller"], sort=False):
        by = g.set_index("stream")
        cells = [f"{float(by.loc[s, 'change_pct']):+.0f}" for s in ("mainline", "ramp", "overall")]
        one = float(by.loc["overall", "one_lane_change_pct"]) if controller == "comc-oracle" else math.nan
        lines.append(
            f"| {scenario} | {LABELS.get(str(controller), controller)} | {' | '.join(cells)} "
            f"| {f'{one:+.0f}' if math.isfinite(one) else ''} |"
        )
    return "\n".join(lines) + "\n"


def _seed_one(batches: list[tuple[Path, dict[str, str]]], scenario: str, variant: str) -> Path | None:
    """The lane table of ``variant``'s seed-1 run of ``scenario``, from the batch that ran it (or None)."""
    for batch, rename in batches:
        controller = next((k for k, v in rename.items() if v == variant), variant)
        if controller == variant and variant in rename:
            continue  # renamed in this batch: its runs are another variant
        lanes = batch / "runs" / f"{scenario}-{controller}-s1" / "lane_cross_sections.parquet"
        if lanes.exists():
            return lanes
    return None


def _while_on(r: object) -> str:
    """`` (CoMC on: c / e)`` for an adaptive variant: its collisions and emergency brakes while CoMC ran."""
    collisions = float(getattr(r, "collisions_comc_on", math.nan))
    brakes = float(getattr(r, "emergency_brakes_comc_on", math.nan))
    if not (math.isfinite(collisions) and math.isfinite(brakes)):
        return ""
    return f" (CoMC on: {int(collisions)} / {int(brakes)})"


def _count(value: float) -> str:
    return str(int(value)) if math.isfinite(value) else ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("runs"))
    parser.add_argument("--out", type=Path, default=Path("results/multilane"))
    parser.add_argument("--one-lane", type=Path, default=Path("results/paper/table6_delay.csv"))
    args = parser.parse_args()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    batches = [(args.runs / name, rename) for name, rename in BATCHES]
    runs = load_variants(batches, load_scenario("2L-2C").planner_params().d_prime)
    table = comparison_table(runs)
    table.to_csv(out / "comparison.csv", index=False)
    one_lane = pd.read_csv(args.one_lane) if args.one_lane.exists() else None
    changes = change_table(table, one_lane)
    order = {v: i for i, v in enumerate(VARIANTS)}
    changes = changes.sort_values(
        ["scenario", "controller"], key=lambda s: s.map(order) if s.name == "controller" else s
    )
    changes.to_csv(out / "changes.csv", index=False)
    plot_multilane_changes(changes, out / "fig_changes.png")
    for scenario in CONTOUR_SCENARIOS:
        upstream_m = load_scenario(scenario).network.upstream_m
        for variant in VARIANTS:
            lanes = _seed_one(batches, scenario, variant)
            if lanes is not None:
                plot_lane_contours(
                    pd.read_parquet(lanes), upstream_m, out / f"lane_contours_{scenario}_{variant}.png",
                    f"{scenario}, {LABELS[variant]}, seed 1: loop speeds per lane",
                )  # fmt: skip
    (out / "multilane.md").write_text(markdown(table, changes))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
