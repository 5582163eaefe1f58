"""The tables of ``comc calibrate``: the trials and their front, the choice, the fit, the seed noise.

Pure functions of the study's trials and the runs' summaries; :func:`comc_sim.experiments.calibrate.finish`
writes what they return. The objectives are :func:`comc_sim.experiments.calibrate.objective_terms`'s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from comc_sim.experiments.calibration_spec import CalibrationSpec

SUMMARY_COLUMNS = (
    "mainline_delay_s", "ramp_delay_s", "overall_delay_s", "throughput_vph", "insertion_backlog",
    "mean_insertion_delay_s",
)  # fmt: skip
"""Per-scenario means over seeds kept for each trial."""

SAFETY_COLUMNS = ("collisions", "teleports", "emergency_brakes")
"""Per-scenario sums over seeds kept for each trial."""

TERMS = (
    "ramp", "mainline", "mainline_delay", "throughput", "unsafe_per_run", "collisions_per_run",
    "teleports_per_run", "emergency_per_run",
)  # fmt: skip
"""The trial attributes the trials table keeps (the two objectives first)."""

PER_SCENARIO = ("mainline_delay_s", "ramp_delay_s", "throughput_vph")
"""Per-scenario results kept in the trials table as ``SCENARIO_COLUMN``."""


def trials_table(spec: CalibrationSpec, trials: Sequence[Any], front: Collection[int]) -> pd.DataFrame:
    """One row per completed trial: values, objectives, feasibility, front membership, results by scenario.

    ``minmax`` is the worse of the two objectives; ``best_minmax_so_far`` its running minimum over the
    feasible trials (the convergence curve of the choice rule).
    """
    rows = []
    for t in trials:
        row: dict[str, Any] = {"trial": t.number, **{p.key: t.params[p.key] for p in spec.parameters}}
        row.update({k: t.user_attrs.get(k, math.nan) for k in TERMS})
        row["feasible"] = all(v <= 0.0 for v in (t.constraints or {}).values())
        row["pareto"] = t.number in front
        for r in t.user_attrs.get("results", []):
            row.update({f"{r['scenario']}_{col}": r.get(col, math.nan) for col in PER_SCENARIO})
        row["profile"] = t.user_attrs.get("profile")
        rows.append(row)
    table = pd.DataFrame(rows).sort_values("trial", ignore_index=True)
    table["minmax"] = table[["ramp", "mainline"]].max(axis=1)
    table["best_minmax_so_far"] = table["minmax"].where(table["feasible"]).cummin().ffill()
    return table


def choose(table: pd.DataFrame, choice: str = "minmax", tolerance: float = 0.0) -> pd.Series:
    """The chosen trial: on the feasible front, the one whose worse objective is smallest.

    Front trials whose worse objective is within ``tolerance`` of the smallest (the objectives' seed
    noise, :func:`noise_tolerance`) are tied: seed noise cannot order them, and the tie goes to the
    smallest sum of the two objectives (the better fit of all the targets together).
    """
    if choice != "minmax":
        raise ValueError(f"choice {choice!r}; allowed: minmax")
    candidates = table[table["pareto"] & table["feasible"]]
    if candidates.empty:
        candidates = table  # no feasible trial: the least bad one, and fit.md says it is infeasible
    tied = candidates[candidates["minmax"] <= candidates["minmax"].min() + tolerance]
    position = int(np.argmin((tied["ramp"] + tied["mainline"]).to_numpy()))
    row: pd.Series = tied.iloc[position]
    return row


def noise_tolerance(noise: pd.DataFrame, seeds: int) -> float:
    """The objectives' seed noise at ``seeds`` seeds a trial (0 without a seed study).

    Per objective the median over the seed study's profiles of its SD, the larger of the two; beyond
    the study's largest number of seeds the SD is scaled by 1/sqrt(k).
    """
    spread = noise.dropna(subset=["sd"]) if "sd" in noise else noise
    if spread.empty:
        return 0.0
    k = min(seeds, int(spread["seeds"].max()))
    at_k = spread[spread["seeds"] == k]
    medians = at_k.groupby("objective")["sd"].median() * math.sqrt(k / seeds)
    return float(medians.max())


def fit_table(
    spec: CalibrationSpec, paper: Any, calibration: pd.DataFrame, validation: pd.DataFrame
) -> pd.DataFrame:
    """Ours beside the paper's base per scenario: calibration seeds and held-out seeds."""
    rows = []
    for seeds_role, frame, seeds in (
        ("calibration", calibration, spec.seeds),
        ("held-out", validation, spec.validation_seeds),
    ):
        for _, r in frame.iterrows():
            scenario = str(r["scenario"])
            role = "calibration" if scenario in spec.scenarios else "validation"
            row: dict[str, Any] = {"scenario": scenario, "role": role, "seeds": f"{seeds_role} {list(seeds)}"}
            for stream, col in (
                ("mainline", "mainline_delay_s"),
                ("ramp", "ramp_delay_s"),
                ("overall", "overall_delay_s"),
            ):
                row[col] = float(r[col])
                row[f"paper_{col}"] = paper.get("delay", "base", scenario, stream)
            row["ramp_error"] = row["ramp_delay_s"] / row["paper_ramp_delay_s"] - 1.0
            row["throughput_vph"] = float(r["throughput_vph"])
            row["paper_throughput_vph"] = paper.throughput("base", scenario)
            for col in ("insertion_backlog", "collisions", "teleports", "emergency_brakes", "runs"):
                row[col] = r[col]
            rows.append(row)
    return pd.DataFrame(rows)


# ---- seed noise ----------------------------------------------------------------------------------
Objectives = Callable[[pd.DataFrame], Mapping[str, float]]
"""Per-scenario means (a frame like ``scenario_results``'s) -> the objectives."""


def seed_noise(
    runs: pd.DataFrame, objectives: Objectives, draws: int = 300, rng_seed: int = 0
) -> pd.DataFrame:
    """The objectives' spread over seed draws, against the number of seeds a trial runs.

    ``runs``: one row per base run (``profile``, ``scenario``, ``seed``, the summary's columns). For
    each profile and each k, ``draws`` bootstrap draws of k of its seeds (with replacement; the same
    seeds in every scenario, as a trial runs them) give the objectives; ``sd`` is their standard
    deviation, ``mean`` their mean. The row ``k = all`` (``seeds`` = the number of seeds) holds the
    objectives of all the seeds, against which the profiles differ.
    """
    rng = np.random.default_rng(rng_seed)
    rows = []
    for profile, frame in runs.groupby("profile", sort=True):
        seeds = sorted(frame["seed"].unique())
        by_seed = {seed: part for seed, part in frame.groupby("seed")}
        for k in range(1, len(seeds) + 1):
            values: dict[str, list[float]] = {}
            for _ in range(draws):
                pick = rng.choice(seeds, size=k, replace=True)
                for name, value in objectives(scenario_means(pd.concat([by_seed[s] for s in pick]))).items():
                    values.setdefault(name, []).append(value)
            for name, vals in values.items():
                rows.append({"profile": profile, "seeds": k, "objective": name,
                             "mean": float(np.mean(vals)), "sd": float(np.std(vals, ddof=1))})  # fmt: skip
        for name, value in objectives(scenario_means(frame)).items():
            rows.append({"profile": profile, "seeds": len(seeds), "objective": name, "all": value})
    table = pd.DataFrame(rows)
    return table.groupby(["profile", "seeds", "objective"], as_index=False).first()


def scenario_means(runs: pd.DataFrame) -> pd.DataFrame:
    """Per scenario: means over seeds of the summary columns, sums of the safety counts (a trial's view)."""
    grouped = runs.groupby("scenario", sort=True)
    out = grouped[list(SUMMARY_COLUMNS)].mean()
    out[list(SAFETY_COLUMNS)] = grouped[list(SAFETY_COLUMNS)].sum()
    out["runs"] = grouped.size()
    return out.reset_index()


# ---- the report ----------------------------------------------------------------------------------
def _pair(row: Any, col: str, digits: int = 1) -> str:
    """``ours [paper]`` for one column of a fit row."""
    paper = row[f"paper_{col}"]
    ptext = "-" if isinstance(paper, float) and math.isnan(paper) else f"{paper:.{digits}f}"
    return f"{row[col]:.{digits}f} [{ptext}]"


def fit_markdown(
    spec: CalibrationSpec,
    values: Mapping[str, float],
    chosen: pd.Series,
    trials: pd.DataFrame,
    fit: pd.DataFrame,
    tolerance: float = 0.0,
) -> str:
    """The fit as a Markdown report: the study, the chosen profile and the table, ours [paper]."""
    front = trials[trials["pareto"] & trials["feasible"]]
    tied = front[front["minmax"] <= front["minmax"].min() + tolerance] if not front.empty else front
    ties = ", ".join(f"#{int(t)}" for t in tied["trial"])
    feasible = "feasible" if bool(chosen["feasible"]) else "INFEASIBLE (no trial met the safety constraint)"
    lines = [
        f"# Calibration `{spec.name}`: base case against the paper's base (Table VI)",
        "",
        f"{len(trials)} trials ({spec.sampler}, {len(spec.parameters)} keys), "
        f"{int(trials['feasible'].sum())} "
        f"feasible (per run: collisions <= {spec.objectives.max_collisions_per_run:g}, teleports <= "
        f"{spec.objectives.max_teleports_per_run:g}, emergency brakes <= "
        f"{spec.objectives.max_emergency_brakes_per_run:g}), "
        f"{len(front)} on the feasible Pareto front (front.png).",
        f"Chosen: trial #{int(chosen['trial'])}, {feasible}, by `{spec.objectives.choice}` (the front's "
        f"trial whose worse objective is smallest; within the seed noise {tolerance:.3f} of it {ties} are "
        f"tied, and the smallest sum of the two objectives wins): ramp {chosen['ramp']:.4f}, mainline "
        f"{chosen['mainline']:.4f} (delay {chosen['mainline_delay']:.4f} + 2C throughput "
        f"{chosen['throughput']:.4f}); per run {chosen['collisions_per_run']:.3f} collisions, "
        f"{chosen['teleports_per_run']:.3f} teleports and "
        f"{chosen['emergency_per_run']:.2f} emergency brakes per run.",
        f"Runs: controller base, {spec.duration_s:g} s; delay = section + insertion wait. Calibration "
        f"scenarios {', '.join(spec.scenarios)}; validation {', '.join(spec.validation_scenarios) or '-'}.",
        "",
        "| parameter | value | bounds | reason |",
        "|---|---|---|---|",
    ]
    for p in spec.parameters:
        lines.append(f"| {p.key} | {values[p.key]:g} | [{p.low:g}, {p.high:g}] | {p.reason} |")
    lines += [
        "",
        "| scenario | role | seeds | main delay [paper] | ramp delay [paper] | ramp vs paper "
        "| overall delay [paper] | throughput [paper] | backlog | collisions | teleports "
        "| emergency brakes |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in fit.iterrows():
        lines.append(
            f"| {r['scenario']} | {r['role']} | {r['seeds']} | {_pair(r, 'mainline_delay_s')} "
            f"| {_pair(r, 'ramp_delay_s')} | {r['ramp_error']:+.0%} | {_pair(r, 'overall_delay_s')} "
            f"| {_pair(r, 'throughput_vph', 0)} | {r['insertion_backlog']:.1f} | {int(r['collisions'])} "
            f"| {int(r['teleports'])} | {int(r['emergency_brakes'])} |"
        )
    lines += ["", "The feasible front (ramp against mainline objective):", "",
              "| trial | ramp | mainline | collisions per run | teleports per run | "
              + " | ".join(p.key for p in spec.parameters) + " |",
              "|---|---|---|---|---|" + "---|" * len(spec.parameters)]  # fmt: skip
    for _, r in front.sort_values("ramp").iterrows():
        vals = " | ".join(f"{r[p.key]:g}" for p in spec.parameters)
        lines.append(
            f"| {int(r['trial'])} | {r['ramp']:.4f} | {r['mainline']:.4f} "
            f"| {r['collisions_per_run']:.3f} | {r['teleports_per_run']:.3f} | {vals} |"
        )
    return "\n".join(lines) + "\n"
