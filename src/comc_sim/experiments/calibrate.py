"""``comc calibrate``: fit the uncontrolled driver behaviour (base case only) to the paper's base case.

The spec (TOML, e.g. ``experiments/calibration.toml``) declares the profile keys to fit with their
bounds and reasons, the calibration and validation scenarios and seeds, the horizon, the objectives
and the budget. The fit has two objectives, one per stream, because the profiles trade one against
the other (SUMO-NOTES, "Ramp-side probe"); optuna's multi-objective sampler (TPE or NSGA-II)
proposes profiles and the study's Pareto front is the result. Each trial is a batch of base runs
(:mod:`comc_sim.experiments.batch`, ``jobs`` processes), so it is parallel and resumable: the optuna
study lives in ``OUT/optuna.db`` (SQLite) and every completed run in ``OUT/batch/runs`` is reused. A
trial's runs are keyed by a hash of its parameter values, so a trial killed mid-way is re-asked with
the same values and picks up its finished runs. The controller is always ``base``: CoMC is never tuned.

Objectives (lower is better), over the calibration scenarios S, delays as means over the seeds::

    ramp     = mean_s ln((ramp_s + c) / (paper_ramp_s + c))^2
    mainline = mean_s ln((main_s + c) / (paper_main_s + c))^2 + w_q ((q_2C - paper_q_2C) / scale_q)^2

with delays as the tables report them (section + insertion wait, :data:`comc_sim.sim.metrics.DELAY_BASIS`).
Constraints, per run: collisions <= ``max_collisions_per_run``, teleports <=
``max_teleports_per_run``, emergency brakes <= ``max_emergency_brakes_per_run`` (a base that
matches by crashing, by removing stuck mergers or by braking hard is no fit). A trial with a
failed run gets :data:`FAILED_LOSS` on both objectives.
:mod:`comc_sim.experiments.calibration_report` picks the profile from the front and writes the tables.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from comc_sim.corridor.behaviour import load_behaviour, profile_toml
from comc_sim.experiments.batch import is_complete, run_batch, run_folder
from comc_sim.experiments.calibration_report import SAFETY_COLUMNS, SUMMARY_COLUMNS, scenario_means
from comc_sim.experiments.calibration_spec import (
    CalibrationSpec,
    ObjectiveSpec,
    ParameterSpec,
    load_calibration_spec,
)
from comc_sim.experiments.spec import BatchSpec, RunTask

__all__ = ["CalibrationSpec", "ObjectiveSpec", "ParameterSpec", "calibrate", "load_calibration_spec"]

FAILED_LOSS = 1e6
"""Objective of a trial with a failed run (it is kept in the study, so the sampler learns to avoid it)."""

DELAYS = ("mainline_delay_s", "ramp_delay_s")
"""The fitted delays of each calibration scenario (the paper's base rows of Table VI)."""


# ---- one trial -----------------------------------------------------------------------------------
def profile_tables(spec: CalibrationSpec, values: Mapping[str, float]) -> dict[str, dict[str, float]]:
    """The base profile's tables with the fitted keys set to ``values``."""
    base = load_behaviour(spec.base_behaviour)
    tables = {"lane_change": dict(base.lane_change), "w99": dict(base.w99)}
    for p in spec.parameters:
        tables[p.table][p.name] = float(values[p.key])
    return tables


def profile_id(values: Mapping[str, float]) -> str:
    """Stable id of a parameter set (the run keys of its batch use it)."""
    text = json.dumps({k: round(float(v), 9) for k, v in sorted(values.items())})
    return "p-" + hashlib.sha1(text.encode()).hexdigest()[:10]


def write_trial_profile(spec: CalibrationSpec, values: Mapping[str, float], out: Path) -> Path:
    """Write the profile file of a parameter set into ``OUT/profiles``; return its path."""
    tables = profile_tables(spec, values)
    path = out / "profiles" / f"{profile_id(values)}.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = profile_toml(path.stem, f"trial profile of {spec.name}", tables["lane_change"], tables["w99"])
    path.write_text(text)
    return path


def trial_batch(
    spec: CalibrationSpec, profile: Path, scenarios: tuple[str, ...], seeds: tuple[int, ...]
) -> BatchSpec:
    """The base runs of one profile."""
    return BatchSpec(
        scenarios=scenarios,
        controllers=("base",),
        seeds=seeds,
        duration_s=spec.duration_s,
        behaviours=(str(profile),),
    )


def scenario_results(batch_dir: Path, tasks: list[RunTask]) -> pd.DataFrame:
    """Per scenario: means over seeds of the delays and throughput, sums of the safety counts."""
    rows = []
    for task in tasks:
        if not is_complete(batch_dir, task):
            continue
        summary = json.loads((run_folder(batch_dir, task) / "summary.json").read_text())
        rows.append({**summary, "scenario": Path(task.scenario).stem, "seed": task.seed})
    if not rows:
        return pd.DataFrame(columns=["scenario", "runs", *SUMMARY_COLUMNS, *SAFETY_COLUMNS])
    runs = pd.DataFrame(rows)
    for col in (*SUMMARY_COLUMNS, *SAFETY_COLUMNS):
        runs[col] = pd.to_numeric(runs[col], errors="coerce")
    return scenario_means(runs)


def objective_terms(results: pd.DataFrame, paper: Any, obj: ObjectiveSpec) -> dict[str, float]:
    """The two objectives and their parts from per-scenario results (see the module docstring)."""
    c = obj.delay_offset_s
    errors: dict[str, list[float]] = {"mainline": [], "ramp": []}
    throughput_term = 0.0
    for _, r in results.iterrows():
        scenario = str(r["scenario"])
        for col, stream in zip(DELAYS, ("mainline", "ramp"), strict=True):
            ours, target = float(r[col]), paper.get("delay", "base", scenario, stream)
            if math.isnan(target):
                continue
            errors[stream].append(
                FAILED_LOSS if math.isnan(ours) else math.log((max(ours, 0.0) + c) / (target + c)) ** 2
            )
        target_q = paper.throughput("base", scenario)
        if not math.isnan(target_q):
            throughput_term += ((float(r["throughput_vph"]) - target_q) / obj.throughput_scale_vph) ** 2
    runs = max(float(results["runs"].sum()), 1.0)
    ramp = sum(errors["ramp"]) / max(len(errors["ramp"]), 1)
    main_delay = sum(errors["mainline"]) / max(len(errors["mainline"]), 1)
    return {
        "ramp": ramp,
        "mainline": main_delay + obj.throughput_weight * throughput_term,
        "mainline_delay": main_delay,
        "throughput": obj.throughput_weight * throughput_term,
        "unsafe_per_run": float(results["collisions"].sum() + results["teleports"].sum()) / runs,
        "collisions_per_run": float(results["collisions"].sum()) / runs,
        "teleports_per_run": float(results["teleports"].sum()) / runs,
        "emergency_per_run": float(results["emergency_brakes"].sum()) / runs,
    }


FAILED_TERMS = {
    "ramp": FAILED_LOSS, "mainline": FAILED_LOSS, "mainline_delay": math.nan, "throughput": math.nan,
    "unsafe_per_run": math.nan, "collisions_per_run": math.nan, "teleports_per_run": math.nan,
    "emergency_per_run": math.nan,
}  # fmt: skip
"""The terms of a trial with a failed run."""


def evaluate(
    spec: CalibrationSpec, values: Mapping[str, float], out: Path, jobs: int
) -> tuple[dict[str, float], pd.DataFrame]:
    """Run (or reuse) the base runs of a parameter set; return its loss terms and per-scenario results."""
    from comc_sim.experiments.report import load_paper_results

    profile = write_trial_profile(spec, values, out)
    batch = trial_batch(spec, profile, spec.scenarios, spec.seeds)
    result = run_batch(batch, out / "batch", jobs=jobs, progress=False)
    results = scenario_results(out / "batch", batch.tasks())
    if not result.ok or int(results["runs"].sum()) < len(batch.tasks()):
        return dict(FAILED_TERMS), results
    return objective_terms(results, load_paper_results(), spec.objectives), results


# ---- the study -----------------------------------------------------------------------------------
OBJECTIVES = ("ramp", "mainline")
"""The study's objectives, in optuna's order."""


def _sampler(spec: CalibrationSpec, seed: int) -> Any:
    import optuna

    if spec.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=spec.population, seed=seed)
    return optuna.samplers.TPESampler(n_startup_trials=spec.startup_trials, multivariate=True, seed=seed)


def _study(spec: CalibrationSpec, out: Path) -> Any:
    """The optuna study in ``OUT/optuna.db``; trials a kill left RUNNING are failed and re-asked."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out.mkdir(parents=True, exist_ok=True)
    study = optuna.create_study(
        study_name=spec.name,
        storage=f"sqlite:///{(out / 'optuna.db').resolve()}",
        load_if_exists=True,
        directions=["minimize"] * len(OBJECTIVES),
    )
    # A resumed study gets a sampler seeded past the trials it holds: the same seed would replay the
    # random start-up draws of the first invocation (they reuse their runs, but waste the budget).
    study.sampler = _sampler(spec, spec.sampler_seed + len(study.trials))
    stale = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    for trial in stale:
        study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
        study.enqueue_trial(trial.params)
    if not study.trials:
        for start in spec.starts:
            study.enqueue_trial({p.key: float(start[p.key]) for p in spec.parameters if p.key in start})
    return study


def completed(study: Any) -> list[Any]:
    """The study's completed trials, in order."""
    import optuna

    return [t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE]


def calibrate(
    spec: CalibrationSpec, out: Path, jobs: int = 2, progress: bool = True, profile_out: Path | None = None
) -> CalibrationResult:
    """Run the seed study and the study to ``spec.trials`` completed trials, then choose, validate, write.

    Returns the :class:`CalibrationResult` of :func:`finish`.
    """
    from tqdm import tqdm

    if spec.seed_study:
        from comc_sim.experiments.spec import load_spec

        run_batch(load_spec(spec.seed_study), out / "seed-study", jobs=jobs, progress=progress)
    study = _study(spec, out)

    def objective(trial: Any) -> tuple[float, ...]:
        values = {p.key: trial.suggest_float(p.key, p.low, p.high, step=p.step) for p in spec.parameters}
        terms, results = evaluate(spec, values, out, jobs)
        for name, value in terms.items():
            trial.set_user_attr(name, value)
        trial.set_user_attr("profile", profile_id(values))
        trial.set_user_attr("results", results.to_dict(orient="records"))
        for count, limit in (
            ("collisions", spec.objectives.max_collisions_per_run),
            ("teleports", spec.objectives.max_teleports_per_run),
            ("emergency", spec.objectives.max_emergency_brakes_per_run),
        ):
            value = terms[f"{count}_per_run"]
            trial.set_constraint(count, 1.0 if math.isnan(value) else value - limit)
        return tuple(terms[name] for name in OBJECTIVES)

    done = len(completed(study))
    with tqdm(total=spec.trials, initial=min(done, spec.trials), unit="trial", disable=not progress) as bar:
        while done < spec.trials:
            study.optimize(objective, n_trials=1)
            done = len(completed(study))
            bar.update(min(done, spec.trials) - bar.n)
            bar.set_postfix(front=len(study.best_trials))
    return finish(spec, study, out, jobs, profile_out)


# ---- the result ----------------------------------------------------------------------------------
@dataclass
class CalibrationResult:
    """What ``calibrate`` wrote."""

    chosen_values: dict[str, float]
    chosen_trial: int
    trials: pd.DataFrame
    fit: pd.DataFrame
    noise: pd.DataFrame
    files: list[Path]


def seed_study_runs(spec: CalibrationSpec, out: Path) -> pd.DataFrame:
    """One row per completed run of the seed study: profile (behaviour and axes), scenario, seed, summary."""
    from comc_sim.experiments.spec import axis_label, load_spec

    rows = []
    for task in load_spec(spec.seed_study).tasks():
        if not is_complete(out / "seed-study", task):
            continue
        summary = json.loads((run_folder(out / "seed-study", task) / "summary.json").read_text())
        profile = "-".join(p for p in (Path(task.behaviour or "").stem, axis_label(task.axes)) if p)
        rows.append({**summary, "profile": profile, "scenario": Path(task.scenario).stem, "seed": task.seed})
    return pd.DataFrame(rows)


def finish(
    spec: CalibrationSpec, study: Any, out: Path, jobs: int, profile_out: Path | None = None
) -> CalibrationResult:
    """Choose the profile on the front, validate it on held-out seeds, write it and the tables and figures."""
    from comc_sim.experiments.calibration_report import (
        choose,
        fit_markdown,
        fit_table,
        noise_tolerance,
        seed_noise,
        trials_table,
    )
    from comc_sim.experiments.report import load_paper_results
    from comc_sim.plots.calibration import plot_convergence, plot_front

    paper = load_paper_results()
    trials = trials_table(spec, completed(study), {t.number for t in study.best_trials})
    trials.to_csv(out / "trials.csv", index=False)
    noise = pd.DataFrame()
    if spec.seed_study:
        runs = seed_study_runs(spec, out)
        noise = seed_noise(runs, lambda means: {
            k: v for k, v in objective_terms(means, paper, spec.objectives).items() if k in OBJECTIVES
        })  # fmt: skip
        noise.to_csv(out / "seed_noise.csv", index=False)
    tolerance = noise_tolerance(noise, len(spec.seeds))
    chosen = choose(trials, spec.objectives.choice, tolerance)
    best = next(t for t in completed(study) if t.number == int(chosen["trial"]))
    values = {p.key: float(best.params[p.key]) for p in spec.parameters}
    tables = profile_tables(spec, values)
    reasons = "; ".join(f"{p.key} in [{p.low:g}, {p.high:g}]" for p in spec.parameters)
    description = (
        f"{spec.description} Fitted by comc calibrate ({len(trials)} trials, {spec.sampler}, "
        f"chosen #{best.number} "
        f"by {spec.objectives.choice}: ramp {chosen['ramp']:.4f}, mainline {chosen['mainline']:.4f}) on "
        f"{', '.join(spec.scenarios)}, seeds {list(spec.seeds)}, {spec.duration_s:g} s; {reasons}."
    ).strip()
    profile_path = profile_out or out / f"{spec.name}.toml"
    profile_path.parent.mkdir(parents=True, exist_ok=True)
    profile_path.write_text(profile_toml(spec.name, description, tables["lane_change"], tables["w99"]))
    calib_results = pd.DataFrame(best.user_attrs["results"])
    valid_results = calib_results.iloc[0:0]
    if spec.validation_seeds:
        profile = write_trial_profile(spec, values, out)
        batch = trial_batch(
            spec, profile, (*spec.scenarios, *spec.validation_scenarios), spec.validation_seeds
        )
        run_batch(batch, out / "batch", jobs=jobs, progress=False)
        valid_results = scenario_results(out / "batch", batch.tasks())
    fit = fit_table(spec, paper, calib_results, valid_results)
    fit.to_csv(out / "fit.csv", index=False)
    (out / "fit.md").write_text(fit_markdown(spec, values, chosen, trials, fit, tolerance))
    title = f"comc calibrate: {spec.name}"
    figures = [
        plot_convergence(trials, noise, len(spec.seeds), out / "convergence.png", title=title),
        plot_front(trials, int(chosen["trial"]), out / "front.png", title=title),
    ]
    files = [profile_path, out / "trials.csv", out / "fit.csv", out / "fit.md", *figures]
    if spec.seed_study:
        files.append(out / "seed_noise.csv")
    return CalibrationResult(values, best.number, trials, fit, noise, files)
