"""Batch reports: Tables V and VI over seeds with 95 % confidence intervals, beside the paper's.

Pure functions over the run folders of a batch (their ``summary.json``); the figures are drawn by
:mod:`comc_sim.plots.report`. ``write_report`` puts CSV and Markdown tables, the figures and
``report.md`` into the batch folder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from comc_sim.config import read_toml
from comc_sim.controllers.names import ADAPTIVE_COMC, PAPER_COMC, paper_key
from comc_sim.corridor.scenario import RAMP_WAIT_LIMIT_S
from comc_sim.experiments.batch import FAILED_DIR, RUNS_DIR
from comc_sim.experiments.energy import ENERGY_COLUMNS, energy_section, energy_table
from comc_sim.experiments.spec import axis_label
from comc_sim.experiments.stats import ci_halfwidth
from comc_sim.planner.inputs import builtin_scenario_dir
from comc_sim.sim.metrics import COMC_METRICS, SAFETY_METRICS, STREAMS, TRAVEL_METRICS
from comc_sim.sim.run_files import check_tables, read_json_object

MEASURES = {"travel_time": "Travel time", "delay": "Delay"}
"""Measure key -> table title (Table V: travel time, Table VI: delay)."""

FIGURE_TABLES = ("trajectories.parquet", "cross_sections.parquet")
"""Run tables the report's figures read."""



def load_runs(batch_dir: Path) -> pd.DataFrame:
    """One row per completed run: its task (scenario, controller, seed) and its summary figures."""
    rows = []
    for summary_path in sorted((batch_dir / RUNS_DIR).glob("*/summary.json")):
        summary = read_json_object(summary_path)
        task_path = summary_path.parent / "task.json"
        task = read_json_object(task_path) if task_path.exists() else {}
        rows.append(
            {
                "run": summary_path.parent.name,
                "scenario": Path(task.get("scenario", summary.get("scenario", "?"))).stem,
                "controller": task.get("controller", summary.get("controller", "?")),
                "seed": task.get("seed", summary.get("seed")),
                "behaviour": summary.get("behaviour", "sumo-default"),
                "axes": axis_label(task.get("axes", [])),
                **{k: v for k, v in summary.items() if not isinstance(v, dict | list)},
            }
        )
    return pd.DataFrame(rows)


def load_failures(batch_dir: Path) -> pd.DataFrame:
    """One row per failed run with its error."""
    rows = [read_json_object(p) for p in sorted((batch_dir / FAILED_DIR).glob("*.json"))]
    return pd.DataFrame([{"run": r["key"], "error": r["error"]} for r in rows], columns=["run", "error"])


def aggregate(runs: pd.DataFrame, columns: list[str]) -> pd.DataFrame:
    """Mean, CI half-width and number of seeds of ``columns`` per scenario and controller."""
    out = []
    for (scenario, controller), group in runs.groupby(["scenario", "controller"], sort=True):
        row: dict[str, Any] = {"scenario": scenario, "controller": controller, "seeds": len(group)}
        for col in columns:
            row[col] = float(group[col].astype(float).mean())
            row[f"{col}_ci95"] = ci_halfwidth(group[col])
        out.append(row)
    return pd.DataFrame(out)


@dataclass(frozen=True)
class PaperResults:
    """Tables V and VI and the 2C throughput of the paper, as ``[measure][controller][scenario]``."""

    values: dict[str, dict[str, dict[str, Any]]]

    def get(self, measure: str, controller: str, scenario: str, stream: str) -> float:
        """One published number, NaN where the paper has none."""
        row = self.values.get(f"{measure}_s", {}).get(paper_key(controller), {}).get(scenario)
        if row is None:
            return math.nan
        return float(row[STREAMS.index(stream)])

    def throughput(self, controller: str, scenario: str) -> float:
        """The published throughput (veh/h), NaN where the paper gives none."""
        value = self.values.get("throughput_vph", {}).get(paper_key(controller), {}).get(scenario)
        return math.nan if value is None else float(value)


def load_paper_results(path: Path | None = None) -> PaperResults:
    """``scenarios/paper-results.toml``."""
    return PaperResults(read_toml(path or builtin_scenario_dir() / "paper-results.toml"))


def results_table(agg: pd.DataFrame, paper: PaperResults, measure: str) -> pd.DataFrame:
    """Table V (``travel_time``) or VI (``delay``): ours (mean, CI) and the paper's, per scenario."""
    rows = []
    for _, r in agg.iterrows():
        row: dict[str, Any] = {"scenario": r["scenario"], "controller": r["controller"], "seeds": r["seeds"]}
        for stream in STREAMS:
            col = f"{stream}_{measure}_s"
            row[col] = r[col]
            row[f"{col}_ci95"] = r[f"{col}_ci95"]
            row[f"paper_{col}"] = paper.get(measure, str(r["controller"]), str(r["scenario"]), stream)
        rows.append(row)
    return pd.DataFrame(rows)


COMPARED = (PAPER_COMC, ADAPTIVE_COMC, "alinea", "fifo-optimal", "virtual-platoon")
"""Controllers compared with base in Fig. 8 (the paper has CoMC only: its changes are NaN for others)."""

CASE_NAMES = {
    "base": "base",
    PAPER_COMC: "CoMC",
    ADAPTIVE_COMC: "CoMC adaptive",
    "alinea": "ALINEA",
    "fifo-optimal": "FIFO-optimal",
    "virtual-platoon": "virtual platoon",
}
"""How the report names the controllers."""


def change_table(agg: pd.DataFrame, paper: PaperResults) -> pd.DataFrame:
    """Change of each controller against base in % (ours and the paper's), per scenario, measure, stream.

    One row per scenario, controller (``COMPARED``), measure and stream; ``value`` is the
    controller's figure, ``base`` base's.
    """
    rows = []
    for scenario, group in agg.groupby("scenario", sort=True):
        by = {str(r["controller"]): r for _, r in group.iterrows()}
        if "base" not in by:
            continue
        for controller in (c for c in COMPARED if c in by):
            for measure in MEASURES:
                for stream in STREAMS:
                    col = f"{stream}_{measure}_s"
                    base, value = float(by["base"][col]), float(by[controller][col])
                    p_base = paper.get(measure, "base", str(scenario), stream)
                    p_value = paper.get(measure, controller, str(scenario), stream)
                    rows.append(
                        {
                            "scenario": scenario,
                            "controller": controller,
                            "measure": measure,
                            "stream": stream,
                            "base": base,
                            "value": value,
                            "change_pct": 100 * (value - base) / base if base else math.nan,
                            "paper_change_pct": 100 * (p_value - p_base) / p_base if p_base else math.nan,
                        }
                    )
    return pd.DataFrame(rows)


def sign_agreement(changes: pd.DataFrame, streams: tuple[str, ...] = ("ramp", "overall")) -> tuple[int, int]:
    """How many delay-change signs (CoMC against base) agree with the paper's: (agreeing, compared)."""
    if changes.empty:
        return 0, 0
    ours = (changes["controller"] == PAPER_COMC) & changes["stream"].isin(streams)
    cells = changes[(changes["measure"] == "delay") & ours]
    cells = cells.dropna(subset=["change_pct", "paper_change_pct"])
    agree = int((np.sign(cells["change_pct"]) == np.sign(cells["paper_change_pct"])).sum())
    return agree, len(cells)


METRIC_COLUMNS = [
    *TRAVEL_METRICS,
    "throughput_vph",
    "vehicles_completed",
    "insertion_backlog",
    "mean_insertion_delay_s",
]
"""Summary figures averaged over seeds."""

SAFETY_COLUMNS = list(SAFETY_METRICS)
"""Safety counts, summed over seeds."""

COMC_COLUMNS = list(COMC_METRICS)
"""CoMC execution figures, averaged over the CoMC runs."""


def fmt(value: float, ci: float = math.nan, digits: int = 2) -> str:
    """``12.34 ± 0.56`` (or just the value without a CI; "-" for NaN)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    text = f"{value:.{digits}f}"
    return text if math.isnan(ci) else f"{text} ± {ci:.{digits}f}"


def markdown_results(table: pd.DataFrame, measure: str) -> str:
    """Table V/VI as Markdown: ours with the 95 % CI over seeds, the paper's in brackets."""
    head = " | ".join(f"{s} {MEASURES[measure].lower()} (s) [paper]" for s in STREAMS)
    lines = [f"| scenario | case | seeds | {head} |", "|---|---|---|" + "---|" * len(STREAMS)]
    for _, r in table.iterrows():
        cells = []
        for stream in STREAMS:
            col = f"{stream}_{measure}_s"
            cells.append(f"{fmt(r[col], r[f'{col}_ci95'])} [{fmt(r[f'paper_{col}'])}]")
        case = CASE_NAMES.get(str(r["controller"]), str(r["controller"]))
        lines.append(f"| {r['scenario']} | {case} | {r['seeds']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown_changes(changes: pd.DataFrame) -> str:
    """Fig. 8 as a table: change of each controller against base, ours and the paper's."""
    if changes.empty:
        return "No scenario of this batch has both a base run and a controlled one: nothing to compare."
    lines = [
        "| scenario | case | measure | mainline % [paper] | ramp % [paper] | overall % [paper] |",
        "|---|---|---|---|---|---|",
    ]
    keys = ["scenario", "controller", "measure"]
    for (scenario, controller, measure), group in changes.groupby(keys, sort=True):
        by = {r["stream"]: r for _, r in group.iterrows()}
        cells = [
            f"{fmt(by[s]['change_pct'], digits=1)} [{fmt(by[s]['paper_change_pct'], digits=1)}]"
            for s in STREAMS
        ]
        case = CASE_NAMES.get(str(controller), str(controller))
        lines.append(
            f"| {scenario} | {case} | {MEASURES[str(measure)].lower()} | " + " | ".join(cells) + " |"
        )
    return "\n".join(lines)


def markdown_frame(frame: pd.DataFrame, digits: int = 2) -> str:
    """A small DataFrame as a Markdown table."""
    cols = list(frame.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in frame.iterrows():
        cells = [fmt(v, digits=digits) if isinstance(v, float) else str(v) for v in r.tolist()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def throughput_table(agg: pd.DataFrame, paper: PaperResults) -> pd.DataFrame:
    """Throughput (veh/h) per scenario and controller, with its CI and the paper's where given."""
    out = agg[["scenario", "controller", "seeds", "throughput_vph", "throughput_vph_ci95"]].copy()
    out["paper_throughput_vph"] = [
        paper.throughput(str(c), str(s)) for s, c in zip(out["scenario"], out["controller"], strict=True)
    ]
    return out


def safety_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Collisions, teleports and emergency brakes summed over seeds, per scenario and controller."""
    present = [c for c in SAFETY_COLUMNS if c in runs]
    return runs.groupby(["scenario", "controller"], sort=True)[present].sum().reset_index()


def comc_table(runs: pd.DataFrame) -> pd.DataFrame:
    """CoMC's execution figures (cycles, platoon size, arrival error, merge failures) per scenario."""
    comc = runs[runs["controller"] == PAPER_COMC]
    present = [c for c in COMC_COLUMNS if c in comc]
    if comc.empty or not present:
        return pd.DataFrame(columns=["scenario", *present])
    return comc.groupby("scenario", sort=True)[present].mean(numeric_only=True).reset_index()


ALINEA_COLUMNS = [
    "meter_cycles",
    "mean_occupancy_pct",
    "target_occupancy_pct",
    "mean_rate_vph",
    "override_cycles",
    "longest_queue_m",
]
"""ALINEA's execution figures, averaged over its runs."""


def alinea_table(runs: pd.DataFrame) -> pd.DataFrame:
    """ALINEA's execution figures (occupancy against its target, rate, overrides, queue) per scenario."""
    alinea = runs[runs["controller"] == "alinea"]
    present = [c for c in ALINEA_COLUMNS if c in alinea]
    if alinea.empty or not present:
        return pd.DataFrame()
    return alinea.groupby("scenario", as_index=False)[present].mean()


def penetration_section(batch_dir: Path, runs: pd.DataFrame, figures: bool) -> list[str]:
    """The penetration sweep of a batch with several CAV shares: table, break-even shares, figure."""
    from comc_sim.experiments.penetration import break_even, from_share, penetration_table

    table = penetration_table(runs)
    table.to_csv(batch_dir / "penetration.csv", index=False)
    even, served = break_even(table), break_even(table, wait_limit_s=RAMP_WAIT_LIMIT_S)
    lines = ["## Mixed traffic: delay against the CAV share", "", markdown_frame(table, digits=2), ""]
    measured = bool(table["ramp_delay_p95_s"].notna().any())  # none in runs made before the measure
    for demand, share in even.items():
        limit = f"; serves the ramp within {RAMP_WAIT_LIMIT_S:g} s (95th pct.) {from_share(served[demand])}"
        lines.append(f"- {demand}: CoMC beats base on overall delay {from_share(share)}{limit * measured}.")
    lines.append("")
    if figures:
        from comc_sim.plots.penetration import plot_penetration

        plot_penetration(table, batch_dir / "fig_penetration.png")
        lines += ["![fig_penetration](fig_penetration.png)", ""]
    return lines


SPLIT_PARTS = ("approach", "formation", "wait_f", "release", "merge", "downstream")
"""Parts of a ramp vehicle's delay in ``summary.json`` (``ramp_delay_<part>_s``, the controller's
``delays.PARTS``; the model's as ``model_ramp_delay_<part>_s``)."""


def ramp_split_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per CoMC scenario: the measured ramp delay, the mean of each part, the model's parts, ratios."""
    comc = runs[runs["controller"] == PAPER_COMC]
    needed = [f"ramp_delay_{p}_s" for p in SPLIT_PARTS] + [f"model_ramp_delay_{p}_s" for p in SPLIT_PARTS]
    if comc.empty or not all(c in comc for c in needed):
        return pd.DataFrame()
    rows = []
    for scenario, group in comc.groupby("scenario", sort=True):
        row: dict[str, Any] = {"scenario": scenario, "seeds": len(group)}
        row["ramp_delay_s"] = float(group["ramp_delay_s"].astype(float).mean())
        row["model_ramp_delay_s"] = float(group["model_ramp_delay_s"].astype(float).mean())
        row["ratio"] = row["ramp_delay_s"] / row["model_ramp_delay_s"]
        if "mean_insertion_delay_ramp_s" in group:  # in ramp_delay_s, not in the parts (the section's)
            row["entry_wait"] = float(group["mean_insertion_delay_ramp_s"].astype(float).mean())
        for part in SPLIT_PARTS:
            row[part] = float(group[f"ramp_delay_{part}_s"].astype(float).mean())
            row[f"model_{part}"] = float(group[f"model_ramp_delay_{part}_s"].astype(float).mean())
        rows.append(row)
    return pd.DataFrame(rows)


def markdown_ramp_split(split: pd.DataFrame) -> str:
    """The ramp-delay split as Markdown: measured part [model's part], per scenario."""
    if split.empty:
        return "No CoMC run of this batch records the ramp-delay split."
    head = " | ".join(f"{p} [model]" for p in SPLIT_PARTS)
    lines = [
        f"| scenario | seeds | ramp delay [model] | ratio | {head} |",
        "|---|---|---|---|" + "---|" * len(SPLIT_PARTS),
    ]
    for _, r in split.iterrows():
        cells = [f"{fmt(r[p], digits=1)} [{fmt(r[f'model_{p}'], digits=1)}]" for p in SPLIT_PARTS]
        lines.append(
            f"| {r['scenario']} | {r['seeds']} | {fmt(r['ramp_delay_s'], digits=1)} "
            f"[{fmt(r['model_ramp_delay_s'], digits=1)}] | {fmt(r['ratio'])} | " + " | ".join(cells) + " |"
        )
    return "\n".join(lines)


def write_report(batch_dir: Path, figures: bool = True) -> Path:
    """Aggregate a batch into CSV and Markdown tables, figures and ``report.md``; return its path."""
    runs = load_runs(batch_dir)
    if runs.empty:
        raise FileNotFoundError(f"{batch_dir}: no completed runs (runs/*/summary.json)")
    if figures:  # the figures read these tables: a corrupt one is an error before anything is written
        check_tables(batch_dir / RUNS_DIR / r / name for r in runs["run"] for name in FIGURE_TABLES)
    paper = load_paper_results()
    agg = aggregate(runs, [c for c in METRIC_COLUMNS if c in runs])
    table5 = results_table(agg, paper, "travel_time")
    table6 = results_table(agg, paper, "delay")
    changes = change_table(agg, paper)
    throughput = throughput_table(agg, paper)
    safety = safety_table(runs)
    execution = comc_table(runs)
    split = ramp_split_table(runs)
    failures = load_failures(batch_dir)
    runs.to_csv(batch_dir / "runs.csv", index=False)
    split.to_csv(batch_dir / "ramp_delay_split.csv", index=False)
    table5.to_csv(batch_dir / "table5_travel_time.csv", index=False)
    table6.to_csv(batch_dir / "table6_delay.csv", index=False)
    changes.to_csv(batch_dir / "changes.csv", index=False)
    throughput.to_csv(batch_dir / "throughput.csv", index=False)
    safety.to_csv(batch_dir / "safety.csv", index=False)
    fuel = energy_table(aggregate(runs, [c for c in ENERGY_COLUMNS if c in runs]))
    if not fuel.empty:
        fuel.to_csv(batch_dir / "energy.csv", index=False)
    images: dict[str, list[str]] = {}
    if figures:
        from comc_sim.plots.report import report_figures

        images = report_figures(batch_dir, runs, changes, split)
    seeds = sorted({int(s) for s in runs["seed"]})
    horizons = sorted({float(d) for d in runs.get("duration_s", pd.Series([np.nan])).dropna()})
    parts = [
        "# comc-sim batch report",
        "",
        f"Batch folder `{batch_dir.name}`: {len(runs)} completed runs, {len(failures)} failed; "
        f"seeds {seeds}; horizon {', '.join(f'{h:.0f} s' for h in horizons)}; "
        f"SUMO {', '.join(sorted(set(map(str, runs.get('sumo_version', ['?'])))))}.",
        "Ours: mean over seeds ± half-width of the 95 % confidence interval (Student t); the paper's "
        "VISSIM values in brackets. Travel time and delay over the measured section (the trip "
        "without its first and last 100 m) plus the wait to enter the network (SUMO's insertion delay), "
        "delay = travel time - ideal time at the design speeds. Driver behaviour: "
        f"{', '.join(sorted(set(map(str, runs.get('behaviour', ['?'])))))}.",
        "",
        "## Table V: travel time",
        "",
        markdown_results(table5, "travel_time"),
        "",
        "## Table VI: delay",
        "",
        markdown_results(table6, "delay"),
        "",
        "## Fig. 8: change against base (CoMC, and ALINEA where the batch has it)",
        "",
        markdown_changes(changes),
        "",
        "Signs of the ramp and overall delay changes that agree with the paper's: "
        "{} of {}.".format(*sign_agreement(changes)),
        "",
        "## Throughput (veh/h leaving the merge area)",
        "",
        markdown_frame(throughput, digits=1),
        "",
        "## Safety (sums over seeds)",
        "",
        markdown_frame(safety, digits=0),
        "",
        *energy_section(fuel, runs),
        "## CoMC execution (means over seeds)",
        "",
        markdown_frame(execution, digits=3),
        "",
        "## Where ramp vehicles lose time: the ramp delay split into parts (s), the model's in brackets",
        "",
        "Means over the ramp vehicles that left the measured section, then over seeds (the `ramp_delays` "
        "table of each run). approach: driving and braking to the queue place; formation: waiting for "
        "the platoon to form (n standing); wait_f: waiting for F after formation; release: F at SC to "
        "MP; merge: MP to the lane change; downstream: the lane change to the section's exit. The "
        "model's parts are eqs. (12)-(20) (`docs/controller.md`).",
        "",
        markdown_ramp_split(split),
        "",
    ]
    metering = alinea_table(runs)
    if not metering.empty:
        metering.to_csv(batch_dir / "alinea.csv", index=False)
        parts += ["## ALINEA execution (means over seeds)", "", markdown_frame(metering, digits=1), ""]
    if "cav_share" in runs and runs["cav_share"].nunique() > 1:
        parts += penetration_section(batch_dir, runs, figures)
    if not failures.empty:
        parts += ["## Failed runs", "", markdown_frame(failures), ""]
    for title, files in images.items():
        parts += [f"## {title}", ""] + [f"![{Path(f).stem}]({f})" for f in files] + [""]
    report = batch_dir / "report.md"
    report.write_text("\n".join(parts))
    return report
