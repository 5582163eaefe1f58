"""CoMC against the per-vehicle strategies: results/strategies/ from the strategies batch.

.venv/bin/comc batch strategies --jobs 2 --out runs/strategies
.venv/bin/python scripts/strategies_results.py runs/strategies [runs/strategies-adaptive] \
    [--off-mode runs/adaptive-off-mode runs/adaptive-handover] [--out results/strategies]

Writes comparison.csv (per scenario and strategy: delays, throughput, fuel and CO2 with their
95 % CI, summed safety counts, the rank by overall delay and the distance to the best), best.csv
(the best strategy per scenario, and the best flow-level and per-vehicle ones), fig_strategies.png
and strategies.md, the tables in Markdown, from one or more batch folders (their runs together).
With --off-mode, the held-out batches too (off_mode.csv): every strategy on the peak and in 1A, and
adaptive CoMC handing over to virtual-platoon and back.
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


def versus(delay_s: float, alone_s: float) -> str:
    """``+12.3 %`` against virtual-platoon alone; "-" without it."""
    return f"{100 * (delay_s / alone_s - 1):+.1f} %" if math.isfinite(alone_s) else "-"


def off_mode_markdown(table: pd.DataFrame, best: pd.DataFrame) -> list[str]:
    """The off-mode batch: adaptive CoMC beside virtual-platoon alone, and how far from the best."""
    lines = ["", "## Held-out seeds: the peak, 1A, and adaptive CoMC handing over", "",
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
                f"| {versus(r['overall_delay_s'], alone)} | {count(r['collisions'])} "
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


def load_batches(folders: list[Path]) -> pd.DataFrame:
    """The completed runs of every folder, together; an error naming a folder without any."""
    frames = []
    for folder in folders:
        runs = load_strategy_runs(folder)
        if runs.empty:
            raise SystemExit(f"{folder}: no completed runs")
        frames.append(runs)
    return pd.concat(frames, ignore_index=True)


def main() -> None:
    raw = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=raw)
    parser.add_argument("batch", type=Path, nargs="+", help="the strategies batch folders")
    parser.add_argument("--out", type=Path, default=Path("results/strategies"))
    parser.add_argument("--off-mode", type=Path, nargs="+", help="the held-out batch folders")
    args = parser.parse_args()
    runs = load_batches(args.batch)
    table = comparison_table(runs)
    best = best_table(table)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "comparison.csv", index=False)
    best.to_csv(args.out / "best.csv", index=False)
    plot_strategies(table, args.out / "fig_strategies.png")
    text = markdown(table, best)
    if args.off_mode is not None:
        off = comparison_table(load_batches(args.off_mode))
        off.to_csv(args.out / "off_mode.csv", index=False)
        text += "\n".join(off_mode_markdown(off, best)) + "\n"
    (args.out / "strategies.md").write_text(text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
