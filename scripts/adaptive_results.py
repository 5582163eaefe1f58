"""Adaptive CoMC's results: results/adaptive/ (CSV, figures, README) from the five adaptive batches.

.venv/bin/comc batch adaptive-peak --jobs 2 --out runs/adaptive-peak
.venv/bin/comc batch adaptive-1a --jobs 2 --out runs/adaptive-1a
.venv/bin/comc batch adaptive-steady --jobs 2 --out runs/adaptive-steady
.venv/bin/comc batch adaptive-surge --jobs 2 --out runs/adaptive-surge
.venv/bin/python scripts/adaptive_results.py [--runs runs] [--out results/adaptive]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd

from comc_sim.experiments.adaptive_results import (
    brakes_by_mode,
    delay_table,
    follow_times,
    mae_pct,
    window_errors,
)
from comc_sim.plots.adaptive import plot_delays, plot_plan_trace

BATCHES = ("adaptive-peak", "adaptive-peak-on", "adaptive-1a", "adaptive-steady", "adaptive-surge")
STEADY = ("1A", "1B", "1C", "2A", "2B", "2C")


def fmt(value: float, ci: float | None = None) -> str:
    if not math.isfinite(value):
        return "-"
    return f"{value:.2f}" if ci is None or not math.isfinite(ci) else f"{value:.2f} ± {ci:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("runs"))
    parser.add_argument("--out", type=Path, default=Path("results/adaptive"))
    args = parser.parse_args()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    dirs = [args.runs / b for b in BATCHES]
    delays = delay_table(dirs)
    delays.to_csv(out / "delays.csv", index=False)
    plot_delays(delays, out / "delays.png")

    errors = []
    steady = args.runs / "adaptive-steady" / "runs"
    for run in sorted(steady.glob("*-comc-s*")):
        scenario, seed = run.name.split("-comc-s")
        if scenario in STEADY:
            e = window_errors(run, scenario, int(seed))
            errors.append(
                {"scenario": scenario, "seed": int(seed), "windows": len(e)}
                | {
                    f"{s}_mae_{a}_pct": mae_pct(e, s, a)
                    for s in ("main", "ramp")
                    for a in ("nominal", "counted")
                }
            )
    est = pd.DataFrame(errors)
    est.to_csv(out / "estimator.csv", index=False)

    surge = args.runs / "adaptive-surge" / "runs"
    follow = []
    for run in sorted(surge.glob("ramp-surge-comc-s*")):
        trace = pd.read_parquet(run / "plan_trace.parquet")
        times = follow_times(trace, "ramp", [(2400.0, 500.0), (4800.0, 300.0)], tol=0.15)
        follow.append({"seed": int(run.name.rsplit("s", 1)[1]), "up_s": times[0], "down_s": times[1]})
        if run.name.endswith("-s1"):
            plot_plan_trace(trace, "ramp-surge, adaptive CoMC, seed 1", out / "plan_trace_ramp_surge_s1.png")
            trace.to_csv(out / "plan_trace_ramp_surge_s1.csv", index=False)
    pd.DataFrame(follow).to_csv(out / "step_follow.csv", index=False)

    brakes = []
    for run in sorted((args.runs / "adaptive-peak" / "runs").glob("peak-comc-s*")):
        trace = pd.read_parquet(run / "plan_trace.parquet")
        brakes.append({"run": run.name, **brakes_by_mode(run)})
        if run.name.endswith("-s1"):
            plot_plan_trace(trace, "peak, adaptive CoMC, seed 1", out / "plan_trace_peak_s1.png")
            trace.to_csv(out / "plan_trace_peak_s1.csv", index=False)
    pd.DataFrame(brakes).fillna(0).to_csv(out / "peak_emergency_brakes_by_mode.csv", index=False)
    write_markdown(out, delays, est, pd.DataFrame(follow), pd.DataFrame(brakes).fillna(0))


def row(*cells: object) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def table(header: list[str], rows: list[str]) -> list[str]:
    return [row(*header), row(*(["---"] * len(header))), *rows]


def write_markdown(
    out: Path, delays: pd.DataFrame, est: pd.DataFrame, follow: pd.DataFrame, brakes: pd.DataFrame
) -> None:
    lines = ["# Adaptive CoMC: results", ""]
    lines += ["Made by `scripts/adaptive_results.py` (its docstring names the batches).", ""]
    lines += ["## Delays (mean ± 95 % CI over seeds) and safety (sums over seeds)", ""]
    header = ["batch", "scenario", "controller", "seeds", "overall delay (s)", "mainline (s)", "ramp (s)"]
    header += ["collisions", "teleports", "emergency brakes", "ramp left waiting at the end (max %)"]
    body = [
        row(
            r["batch"], r["scenario"], r["controller"], r["seeds"],
            fmt(r["overall_delay_s"], r["overall_delay_s_ci95"]),
            fmt(r["mainline_delay_s"], r["mainline_delay_s_ci95"]),
            fmt(r["ramp_delay_s"], r["ramp_delay_s_ci95"]),
            r["collisions"], r["teleports"], r["emergency_brakes"],
            "-" if math.isnan(r["ramp_backlog_max_pct"]) else f"{r['ramp_backlog_max_pct']:.1f}",
        )
        for _, r in delays.iterrows()
    ]
    lines += table(header, body)
    if not est.empty:
        lines += ["", "## Estimator: 5-minute windows, mean absolute error (% of the demanded flow)", ""]
        lines += ["nominal: the scenario's rate; counted: the vehicles demanded in the window.", ""]
        header = ["scenario", "seeds", "main vs nominal", "ramp vs nominal"]
        header += ["main vs counted", "ramp vs counted"]
        cols = [f"{s}_mae_{a}_pct" for a in ("nominal", "counted") for s in ("main", "ramp")]
        body = [row(sc, len(g), *(f"{g[c].mean():.1f}" for c in cols)) for sc, g in est.groupby("scenario")]
        lines += table(header, body)
    if not follow.empty:
        lines += ["", "## Step following (ramp-surge): the plan's ramp input within 15 % of the demand", ""]
        body = [row(int(r["seed"]), f"{r['up_s']:.0f}", f"{r['down_s']:.0f}") for _, r in follow.iterrows()]
        lines += table(["seed", "300 -> 500 veh/h at 2400 s (s)", "500 -> 300 veh/h at 4800 s (s)"], body)
    if not brakes.empty:
        lines += ["", "## Peak: emergency-brake warnings of the adaptive runs by mode (sumo.log)", ""]
        cols = [c for c in brakes.columns if c != "run"]
        body = [row(r["run"], *(int(r[c]) for c in cols)) for _, r in brakes.iterrows()]
        lines += table(["run", *cols], body)
    (out / "report.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
