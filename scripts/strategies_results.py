"""CoMC against the per-vehicle strategies: results/strategies/ from the strategies batch.

.venv/bin/comc batch strategies --jobs 2 --out runs/strategies
.venv/bin/python scripts/strategies_results.py runs/strategies [--out results/strategies]

Writes comparison.csv (per scenario and strategy: delays, throughput, fuel and CO2 with their
95 % CI, summed safety counts, the rank by overall delay and the distance to the best), best.csv
(the best strategy per scenario, and the best flow-level and per-vehicle ones), fig_strategies.png
and strategies.md, the tables in Markdown. With --off-mode, the adaptive-off-mode batch too
(off_mode.csv): adaptive CoMC with virtual-platoon merging while CoMC is off, beside virtual-platoon
alone on the same seeds.
"""

from __future__ import annotations

import argparse
import functools
import math
from pathlib import Path

import pandas as pd

from comc_sim.experiments import report
from comc_sim.experiments.strategies_results import LABELS, best_table, comparison_table, load_strategy_runs
from comc_sim.plots.strategies import plot_strategies

fmt = functools.partial(report.fmt, digits=1)
"""The report's ``12.3 ± 0.4``, to one decimal unless told."""


def count(value: float) -> str:
    return "-" if not math.isfinite(value) else f"{int(value)}"


def off_mode_markdown(table: pd.DataFrame, best: pd.DataFrame) -> list[str]:
    """The off-mode batch: adaptive CoMC beside virtual-platoon alone, and how far from the best."""
    lines = ["", "## Adaptive CoMC with virtual-platoon off (held-out seeds)", "",
             "| scenario | strategy | seeds | overall delay (s) | vs virtual platoon alone | collisions "
             "| teleports | emergency brakes (CoMC on / off) | CoMC on (s per run) |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for scenario, group in table.groupby("scenario", sort=True):
        by = group.set_index("controller")
        alone = by["overall_delay_s"].get("virtual-platoon", math.nan)
        for controller, r in by.iterrows():
            split = f"{count(r['emergency_brakes'])}"
            if controller == "comc":
                on, off = count(r["emergency_brakes_comc_on"]), count(r["emergency_brakes_comc_off"])
                split += f" ({on} / {off})"
            lines.append(
                f"| {scenario} | {LABELS.get(str(controller), controller)} | {r['seeds']} "
                f"| {fmt(r['overall_delay_s'], r['overall_delay_s_ci95'])} "
                f"| {100 * (r['overall_delay_s'] / alone - 1):+.1f} % | {count(r['collisions'])} "
                f"| {count(r['teleports'])} | {split} "
                f"| {fmt(r.get('adaptive_active_s', math.nan), digits=0)} |"
            )
    return lines


def markdown(table: pd.DataFrame, best: pd.DataFrame) -> str:
    lines = [
        "# Strategies side by side",
        "",
        "Means over the seeds ± half-width of the 95 % CI; safety counts summed over the seeds.",
        "Made by `scripts/strategies_results.py` from the batch of `experiments/strategies.toml`.",
        "",
        "| scenario | strategy | seeds | mainline delay (s) | ramp delay (s) | overall delay (s) | vs best |"
        " throughput (veh/h) | fuel (l/100 km) | CO2 (g/km) | collisions | teleports | emergency brakes |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in table.iterrows():
        brakes = count(r.get("emergency_brakes", math.nan))
        if r["controller"] == "comc" and math.isfinite(r.get("emergency_brakes_comc_on", math.nan)):
            brakes += f" ({count(r['emergency_brakes_comc_on'])} with CoMC on)"
        lines.append(
            f"| {r['scenario']} | {LABELS.get(r['controller'], r['controller'])} | {r['seeds']} "
            f"| {fmt(r['mainline_delay_s'], r['mainline_delay_s_ci95'])} "
            f"| {fmt(r['ramp_delay_s'], r['ramp_delay_s_ci95'])} "
            f"| {fmt(r['overall_delay_s'], r['overall_delay_s_ci95'])} | +{r['overall_vs_best_pct']:.0f} % "
            f"| {fmt(r['throughput_vph'], digits=0)} "
            f"| {fmt(r['overall_fuel_l_per_100km'], r['overall_fuel_l_per_100km_ci95'], digits=2)} "
            f"| {fmt(r['overall_co2_g_per_km'], r['overall_co2_g_per_km_ci95'], digits=0)} "
            f"| {count(r['collisions'])} | {count(r['teleports'])} | {brakes} |"
        )
    lines += ["", "## Best per scenario (overall delay)", "",
              "| scenario | best | overall delay (s) | best flow-level | (s) | best per-vehicle | (s) |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    for _, r in best.iterrows():
        keys = ("best", "best_flow_level", "best_per_vehicle")
        best_name, flow_name, vehicle_name = (LABELS.get(r[k], r[k]) for k in keys)
        lines.append(
            f"| {r['scenario']} | {best_name} | {fmt(r['best_overall_delay_s'])} "
            f"| {flow_name} | {fmt(r['flow_level_delay_s'])} "
            f"| {vehicle_name} | {fmt(r['per_vehicle_delay_s'])} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    raw = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=raw)
    parser.add_argument("batch", type=Path, help="the strategies batch folder")
    parser.add_argument("--out", type=Path, default=Path("results/strategies"))
    parser.add_argument("--off-mode", type=Path, help="the adaptive-off-mode batch folder")
    args = parser.parse_args()
    runs = load_strategy_runs(args.batch)
    if runs.empty:
        raise SystemExit(f"{args.batch}: no completed runs")
    table = comparison_table(runs)
    best = best_table(table)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "comparison.csv", index=False)
    best.to_csv(args.out / "best.csv", index=False)
    plot_strategies(table, args.out / "fig_strategies.png")
    text = markdown(table, best)
    if args.off_mode is not None:
        off_runs = load_strategy_runs(args.off_mode)
        if off_runs.empty:
            raise SystemExit(f"{args.off_mode}: no completed runs")
        off = comparison_table(off_runs)
        off.to_csv(args.out / "off_mode.csv", index=False)
        text += "\n".join(off_mode_markdown(off, best)) + "\n"
    (args.out / "strategies.md").write_text(text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
