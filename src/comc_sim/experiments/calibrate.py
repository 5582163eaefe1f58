"""``comc calibrate``: fit the uncontrolled driver behaviour (base case only) to the paper's base case.

The spec (TOML, e.g. ``experiments/calibration.toml``) declares the profile keys to fit with their
bounds and reasons, the calibration and validation scenarios and seeds, the horizon, the loss
weights and the budget. optuna's TPE sampler proposes profiles; each trial is a batch of base runs
(:mod:`comc_sim.experiments.batch`, ``jobs`` processes), so it is parallel and resumable: the optuna
study lives in ``OUT/optuna.db`` (SQLite) and every completed run in ``OUT/batch/runs`` is reused. A trial's
runs are keyed by a hash of its parameter values, so a trial killed mid-way is re-asked with the
same values and picks up its finished runs. The controller is always ``base``: CoMC is never tuned.

Loss (lower is better), over the calibration scenarios S, means over the seeds::

    sum_s [ln((main_s + c) / (paper_main_s + c))^2 + ln((ramp_s + c) / (paper_ramp_s + c))^2]
    + w_q ((q_2C - paper_q_2C) / scale_q)^2 + w_u (collisions + teleports) / runs
    + w_e emergency_brakes / runs

with delays as the tables report them (section + insertion wait, :data:`comc_sim.sim.metrics.DELAY_BASIS`);
a trial with a failed run gets :data:`FAILED_LOSS`.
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
from comc_sim.experiments.calibration_spec import (
    CalibrationSpec,
    LossSpec,
    ParameterSpec,
    load_calibration_spec,
)
from comc_sim.experiments.spec import BatchSpec, RunTask

__all__ = ["CalibrationSpec", "LossSpec", "ParameterSpec", "calibrate", "load_calibration_spec"]

FAILED_LOSS = 1e6
"""Loss of a trial with a failed run (it is kept in the study, so TPE learns to avoid it)."""

DELAYS = ("mainline_delay_s", "ramp_delay_s")
"""The fitted delays of each calibration scenario (the paper's base rows of Table VI)."""

SUMMARY_COLUMNS = (
    "mainline_delay_s", "ramp_delay_s", "overall_delay_s", "throughput_vph", "insertion_backlog",
    "mean_insertion_delay_s",
)  # fmt: skip
"""Per-scenario means over seeds kept for each trial."""

SAFETY_COLUMNS = ("collisions", "teleports", "emergency_brakes")
"""Per-scenario sums over seeds kept for each trial."""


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
        rows.append({"scenario": Path(task.scenario).stem, "seed": task.seed, **summary})
    if not rows:
        return pd.DataFrame(columns=["scenario", "runs", *SUMMARY_COLUMNS, *SAFETY_COLUMNS])
    runs = pd.DataFrame(rows)
    for col in (*SUMMARY_COLUMNS, *SAFETY_COLUMNS):
        runs[col] = pd.to_numeric(runs[col], errors="coerce")
    grouped = runs.groupby("scenario", sort=True)
    out = grouped[list(SUMMARY_COLUMNS)].mean()
    out[list(SAFETY_COLUMNS)] = grouped[list(SAFETY_COLUMNS)].sum()
    out["runs"] = grouped.size()
    return out.reset_index()


def loss_terms(results: pd.DataFrame, paper: Any, loss: LossSpec) -> dict[str, float]:
    """The loss and its parts from per-scenario results (see the module docstring)."""
    c = loss.delay_offset_s
    delay_term = 0.0
    throughput_term = 0.0
    runs = float(results["runs"].sum())
    for _, r in results.iterrows():
        scenario = str(r["scenario"])
        for col, stream in zip(DELAYS, ("mainline", "ramp"), strict=True):
            ours, target = float(r[col]), paper.get("delay", "base", scenario, stream)
            if math.isnan(target):
                continue
            delay_term += (
                FAILED_LOSS if math.isnan(ours) else math.log((max(ours, 0.0) + c) / (target + c)) ** 2
            )
        target_q = paper.throughput("base", scenario)
        if not math.isnan(target_q):
            throughput_term += ((float(r["throughput_vph"]) - target_q) / loss.throughput_scale_vph) ** 2
    unsafe = float(results["collisions"].sum() + results["teleports"].sum())
    brakes = float(results["emergency_brakes"].sum())
    terms = {
        "delay": delay_term,
        "throughput": loss.throughput_weight * throughput_term,
        "unsafe": loss.unsafe_weight * unsafe / max(runs, 1.0),
        "emergency": loss.emergency_brake_weight * brakes / max(runs, 1.0),
    }
    terms["loss"] = sum(terms.values())
    return terms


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
        return {"delay": math.nan, "throughput": math.nan, "unsafe": math.nan, "emergency": math.nan,
                "loss": FAILED_LOSS}, results  # fmt: skip
    return loss_terms(results, load_paper_results(), spec.loss), results


# ---- the study -----------------------------------------------------------------------------------
@dataclass
class CalibrationResult:
    """What ``calibrate`` wrote."""

    best_values: dict[str, float]
    best_loss: float
    trials: pd.DataFrame
    fit: pd.DataFrame
    files: list[Path]


def _study(spec: CalibrationSpec, out: Path) -> Any:
    """The optuna study in ``OUT/optuna.db``; trials a kill left RUNNING are failed and re-asked."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out.mkdir(parents=True, exist_ok=True)
    study = optuna.create_study(
        study_name=spec.name,
        storage=f"sqlite:///{(out / 'optuna.db').resolve()}",
        load_if_exists=True,
        direction="minimize",
    )
    # A resumed study gets a sampler seeded past the trials it holds: the same seed would replay the
    # random start-up draws of the first invocation (they reuse their runs, but waste the budget).
    study.sampler = optuna.samplers.TPESampler(seed=spec.sampler_seed + len(study.trials))
    stale = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    for trial in stale:
        study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
        study.enqueue_trial(trial.params)
    if not study.trials and spec.start:
        study.enqueue_trial({p.key: float(spec.start[p.key]) for p in spec.parameters if p.key in spec.start})
    return study


def _completed(study: Any) -> list[Any]:
    import optuna

    return [t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.COMPLETE]


def calibrate(
    spec: CalibrationSpec, out: Path, jobs: int = 2, progress: bool = True, profile_out: Path | None = None
) -> CalibrationResult:
    """Run the study to ``spec.trials`` completed trials, then validate the best profile and write it."""
    from tqdm import tqdm

    study = _study(spec, out)

    def objective(trial: Any) -> float:
        values = {p.key: trial.suggest_float(p.key, p.low, p.high, step=p.step) for p in spec.parameters}
        terms, results = evaluate(spec, values, out, jobs)
        for name, value in terms.items():
            trial.set_user_attr(name, value)
        trial.set_user_attr("profile", profile_id(values))
        trial.set_user_attr("results", results.to_dict(orient="records"))
        return terms["loss"]

    done = len(_completed(study))
    with tqdm(total=spec.trials, initial=min(done, spec.trials), unit="trial", disable=not progress) as bar:
        while done < spec.trials:
            study.optimize(objective, n_trials=1)
            done = len(_completed(study))
            bar.update(min(done, spec.trials) - bar.n)
            best = study.best_trial
            bar.set_postfix(best=f"{best.value:.3f}", trial=best.number)
    return finish(spec, study, out, jobs, profile_out)


def trials_table(study: Any) -> pd.DataFrame:
    """One row per completed trial: number, values, loss terms, best so far."""
    rows = []
    for t in _completed(study):
        row = {"trial": t.number, **t.params}
        row.update({k: t.user_attrs.get(k) for k in ("loss", "delay", "throughput", "unsafe", "emergency")})
        row["profile"] = t.user_attrs.get("profile")
        rows.append(row)
    table = pd.DataFrame(rows).sort_values("trial", ignore_index=True)
    table["best_so_far"] = table["loss"].cummin()
    return table


def fit_table(spec: CalibrationSpec, calibration: pd.DataFrame, validation: pd.DataFrame) -> pd.DataFrame:
    """Ours beside the paper's base per scenario: calibration seeds and held-out seeds."""
    from comc_sim.experiments.report import load_paper_results

    paper = load_paper_results()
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
            row["throughput_vph"] = float(r["throughput_vph"])
            row["paper_throughput_vph"] = paper.throughput("base", scenario)
            for col in ("insertion_backlog", *SAFETY_COLUMNS, "runs"):
                row[col] = r[col]
            rows.append(row)
    return pd.DataFrame(rows)


def finish(
    spec: CalibrationSpec, study: Any, out: Path, jobs: int, profile_out: Path | None = None
) -> CalibrationResult:
    """Write the best profile, the trials, the fit table (with held-out seeds) and the convergence figure."""
    from comc_sim.plots.calibration import plot_convergence

    best = study.best_trial
    values = {p.key: float(best.params[p.key]) for p in spec.parameters}
    tables = profile_tables(spec, values)
    reasons = "; ".join(f"{p.key} in [{p.low:g}, {p.high:g}]" for p in spec.parameters)
    description = (
        f"{spec.description} Fitted by comc calibrate ({len(_completed(study))} trials, best #{best.number}, "
        f"loss {best.value:.4f}) on {', '.join(spec.scenarios)}, seeds {list(spec.seeds)}, "
        f"{spec.duration_s:g} s; {reasons}."
    ).strip()
    profile_path = profile_out or out / f"{spec.name}.toml"
    profile_path.parent.mkdir(parents=True, exist_ok=True)
    profile_path.write_text(profile_toml(spec.name, description, tables["lane_change"], tables["w99"]))
    trials = trials_table(study)
    trials.to_csv(out / "trials.csv", index=False)
    calib_results = pd.DataFrame(best.user_attrs["results"])
    valid_results = calib_results.iloc[0:0]
    if spec.validation_seeds:
        profile = write_trial_profile(spec, values, out)
        scenarios = (*spec.scenarios, *spec.validation_scenarios)
        batch = trial_batch(spec, profile, scenarios, spec.validation_seeds)
        run_batch(batch, out / "batch", jobs=jobs, progress=False)
        valid_results = scenario_results(out / "batch", batch.tasks())
    fit = fit_table(spec, calib_results, valid_results)
    fit.to_csv(out / "fit.csv", index=False)
    (out / "fit.md").write_text(fit_markdown(spec, values, best, fit))
    figure = plot_convergence(trials, out / "convergence.png", title=f"comc calibrate: {spec.name}")
    files = [profile_path, out / "trials.csv", out / "fit.csv", out / "fit.md", figure]
    return CalibrationResult(values, float(best.value), trials, fit, files)


def _pair(row: Any, col: str, digits: int = 1) -> str:
    """``ours [paper]`` for one column of a fit row."""
    paper = row[f"paper_{col}"]
    ptext = "-" if isinstance(paper, float) and math.isnan(paper) else f"{paper:.{digits}f}"
    return f"{row[col]:.{digits}f} [{ptext}]"


def fit_markdown(spec: CalibrationSpec, values: Mapping[str, float], best: Any, fit: pd.DataFrame) -> str:
    """The fit as a Markdown report: the parameters and the table, ours [paper]."""
    terms = ", ".join(
        f"{k} {best.user_attrs.get(k, math.nan):.4f}" for k in ("delay", "throughput", "unsafe", "emergency")
    )
    lines = [
        f"# Calibration `{spec.name}`: base case against the paper's base (Table VI)",
        "",
        f"Best trial #{best.number}, loss {best.value:.4f} ({terms}).",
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
        "| scenario | role | seeds | main delay [paper] | ramp delay [paper] | overall delay [paper] "
        "| throughput [paper] | backlog | collisions | teleports | emergency brakes |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in fit.iterrows():
        lines.append(
            f"| {r['scenario']} | {r['role']} | {r['seeds']} | {_pair(r, 'mainline_delay_s')} "
            f"| {_pair(r, 'ramp_delay_s')} | {_pair(r, 'overall_delay_s')} | {_pair(r, 'throughput_vph', 0)} "
            f"| {r['insertion_backlog']:.1f} | {int(r['collisions'])} | {int(r['teleports'])} "
            f"| {int(r['emergency_brakes'])} |"
        )
    return "\n".join(lines) + "\n"
