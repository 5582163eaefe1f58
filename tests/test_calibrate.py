"""``comc calibrate``: spec errors, the objectives by hand, the choice, a tiny real study that resumes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import optuna
import pandas as pd
import pytest

from comc_sim.config import ConfigError
from comc_sim.corridor.behaviour import load_behaviour
from comc_sim.experiments.calibrate import (
    ObjectiveSpec,
    calibrate,
    load_calibration_spec,
    objective_terms,
    profile_id,
)
from comc_sim.experiments.calibration_report import choose, noise_tolerance, seed_noise
from comc_sim.experiments.report import load_paper_results
from comc_sim.experiments.spec import load_spec

HEAD = 'name = "t"\nscenarios = ["1A"]\nseeds = [101]\nduration_s = 150.0\ntrials = 2\n'
PARAM = '[[parameter]]\nkey = "lane_change.lc_assertive"\nlow = 1.0\nhigh = 2.0\nreason = "r"\n'


def write(path: Path, body: str) -> Path:
    path.write_text(body)
    return path


BAD_SPECS = [
    (HEAD + PARAM.replace("lane_change.lc_assertive", "w99.cc1_s"), r"'w99\.cc1_s' is fixed by Table III"),
    (HEAD + PARAM.replace("high = 2.0", "high = 1.0"), r"low = 1\.0 must be below high = 1\.0"),
    (HEAD + PARAM.replace("high = 2.0", "high = 200.0"), r"lc_assertive: 200\.0 is out of range"),
    (HEAD + PARAM.replace("lane_change.lc_assertive", "lane_change.lc_courage"), r"unknown key 'lc_courage'"),
    (HEAD + 'controllers = ["comc"]\n' + PARAM, r"unknown key 'controllers'"),
    (HEAD + "validation_seeds = [101]\n" + PARAM, r"validation_seeds repeat calibration seeds \[101\]"),
    (HEAD + 'validation_scenarios = ["1A"]\n' + PARAM, r"validation_scenarios repeat calibration scenarios"),
    (HEAD, r"parameter: missing"),
    (
        HEAD + PARAM + "[objectives]\nmax_teleports_per_run = -1.0\n",
        r"\[objectives\]\.max_teleports_per_run: -1\.0 is out of range",
    ),
    (HEAD + PARAM + '[objectives]\nchoice = "best"\n', r"choice = 'best'; allowed: minmax"),
    (HEAD + 'sampler = "cmaes"\n' + PARAM, r"sampler = 'cmaes'; allowed: tpe, nsga2"),
    (HEAD + "population = 1\n" + PARAM, r"population = 1; allowed a whole number >= 2"),
    (
        HEAD + '[[starts]]\n"lane_change.lc_assertive" = 5.0\n' + PARAM,
        r"starts #1: lane_change.lc_assertive = 5\.0; allowed \[1, 2\]",
    ),
    (
        HEAD + '[[starts]]\n"lane_change.lc_sigma" = 0.5\n' + PARAM,
        r"starts #1: 'lane_change.lc_sigma' is not a \[\[parameter\]\] key",
    ),
    (HEAD + 'seed_study = "paper"\n' + PARAM, r"seed_study 'paper': controllers must be \[\"base\"\]"),
]


@pytest.mark.parametrize(("body", "message"), BAD_SPECS)
def test_bad_specs_name_file_and_key(tmp_path: Path, body: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_calibration_spec(write(tmp_path / "c.toml", body))


def test_shipped_spec_follows_the_protocol() -> None:
    spec = load_calibration_spec(Path(__file__).parents[1] / "experiments" / "calibration.toml")
    assert "2C" in spec.scenarios and len(spec.scenarios) == 4 and len(spec.validation_scenarios) == 2
    assert not set(spec.seeds) & set(range(1, 11)) and not set(spec.validation_seeds) & set(range(1, 11))
    assert spec.duration_s == 3600.0
    assert all(p.table == "lane_change" for p in spec.parameters)
    assert spec.sampler in ("tpe", "nsga2") and len(spec.parameters) == 8 and spec.starts
    # the seed study measures the noise at the trials' own seeds, and none of them is held out
    study = load_spec(spec.seed_study)
    assert set(spec.seeds) <= set(study.seeds) and not set(study.seeds) & set(spec.validation_seeds)


def test_objectives_by_hand() -> None:
    results = pd.DataFrame(
        [
            {"scenario": "1A", "mainline_delay_s": 1.02, "ramp_delay_s": 15.73, "throughput_vph": 1900.0,
             "collisions": 0, "teleports": 0, "emergency_brakes": 4, "runs": 2},
            {"scenario": "2C", "mainline_delay_s": 45.0, "ramp_delay_s": 2 * 72.81 + 5.0,
             "throughput_vph": 2228.5,
             "collisions": 1, "teleports": 1, "emergency_brakes": 0, "runs": 2},
        ]
    )  # fmt: skip
    terms = objective_terms(results, load_paper_results(), ObjectiveSpec())
    main_2c = math.log((45.0 + 5.0) / (235.72 + 5.0)) ** 2  # 1A's mainline hits the paper exactly
    assert terms["ramp"] == pytest.approx((0.0 + math.log(2.0) ** 2) / 2)  # 1A exact, 2C twice (+ c)
    assert terms["mainline_delay"] == pytest.approx(main_2c / 2)
    assert terms["throughput"] == pytest.approx(0.25)  # 100 veh/h above 2128.5, scale 100, weight 0.25
    assert terms["mainline"] == pytest.approx(main_2c / 2 + 0.25)
    assert terms["unsafe_per_run"] == pytest.approx(2 / 4)
    assert terms["emergency_per_run"] == pytest.approx(1.0)
    assert terms["collisions_per_run"] == pytest.approx(1 / 4) == terms["teleports_per_run"]


def test_choice_is_the_feasible_front_point_with_the_smallest_worse_objective() -> None:
    table = pd.DataFrame(
        {"trial": [0, 1, 2, 3], "ramp": [0.01, 0.2, 0.3, 0.05], "mainline": [0.9, 0.25, 0.1, 0.05],
         "feasible": [True, True, True, False], "pareto": [True, True, True, True]}
    )  # fmt: skip
    table["minmax"] = table[["ramp", "mainline"]].max(axis=1)
    assert int(choose(table)["trial"]) == 1  # 3 is better on both, but unsafe
    # within the seed noise 1 (0.25) and 2 (0.3) are tied: the smaller sum wins (2: 0.4 against 0.45)
    assert int(choose(table, tolerance=0.06)["trial"]) == 2
    assert int(choose(table, tolerance=0.04)["trial"]) == 1


def test_noise_tolerance_is_the_larger_objectives_median_sd_scaled_past_the_study() -> None:
    noise = pd.DataFrame(
        {"profile": ["a", "b", "c"] * 2, "seeds": [4] * 6, "objective": ["ramp"] * 3 + ["main"] * 3,
         "sd": [0.01, 0.02, 0.03, 0.1, 0.3, 0.2]}
    )  # fmt: skip
    assert noise_tolerance(noise, 4) == pytest.approx(0.2)
    assert noise_tolerance(noise, 16) == pytest.approx(0.1)  # 1/sqrt(k) beyond the study's 4 seeds
    assert noise_tolerance(pd.DataFrame(), 6) == 0.0


def test_seed_noise_shrinks_with_seeds_and_is_zero_without_noise() -> None:
    rows = []
    for seed in range(6):
        for scenario in ("1A", "2C"):
            noisy = 10.0 + 4.0 * (seed % 3)
            rows.append({"profile": "p", "scenario": scenario, "seed": seed, "mainline_delay_s": noisy,
                         "ramp_delay_s": 20.0, "overall_delay_s": 12.0, "throughput_vph": 2000.0,
                         "insertion_backlog": 0, "mean_insertion_delay_s": 0.5,
                         "collisions": 0, "teleports": 0, "emergency_brakes": 0})  # fmt: skip
    def objectives(means: pd.DataFrame) -> dict[str, float]:
        return {"main": float(means["mainline_delay_s"].mean()), "ramp": float(means["ramp_delay_s"].mean())}

    noise = seed_noise(pd.DataFrame(rows), objectives, draws=400)
    main = noise[(noise["objective"] == "main")].set_index("seeds")["sd"]
    assert main[1] > main[3] > main[6] > 0.0
    assert main[1] == pytest.approx(np.std([10.0, 14.0, 18.0]), rel=0.15)
    assert (noise[noise["objective"] == "ramp"]["sd"].dropna() == 0.0).all()
    assert noise.dropna(subset=["all"])["all"].tolist() == [14.0, 20.0]


def test_profile_id_is_stable() -> None:
    assert profile_id({"a": 1.0, "b": 2.5}) == profile_id({"b": 2.5, "a": 1.0})
    assert profile_id({"a": 1.0}) != profile_id({"a": 1.01})


@pytest.mark.integration
def test_tiny_calibration_writes_profile_front_fit_and_figures_and_resumes(tmp_path: Path) -> None:
    spec = load_calibration_spec(write(tmp_path / "c.toml", HEAD + PARAM))
    out = tmp_path / "study"
    out.mkdir()
    # A trial left RUNNING, as kill -9 leaves it: it is failed and asked again with the same value.
    killed = optuna.create_study(
        study_name="t", storage=f"sqlite:///{out / 'optuna.db'}", directions=["minimize", "minimize"]
    ).ask()
    killed_value = killed.suggest_float("lane_change.lc_assertive", 1.0, 2.0, step=0.01)
    result = calibrate(spec, out, jobs=2, progress=False)
    assert len(result.trials) == 2 and result.trials["trial"].tolist() == [1, 2]
    assert result.trials["lane_change.lc_assertive"].iloc[0] == killed_value
    assert result.trials["pareto"].any() and {"1A_ramp_delay_s", "minmax", "feasible"} <= set(result.trials)
    profile = load_behaviour(str(out / "t.toml"))
    assert profile.lane_change["lc_assertive"] == result.chosen_values["lane_change.lc_assertive"]
    assert profile.lane_change["lc_cooperative"] == 1.0  # the base profile's other keys are kept
    for name in ("convergence.png", "front.png"):
        assert (out / name).stat().st_size > 0
    assert f"Chosen: trial #{result.chosen_trial}" in (out / "fit.md").read_text()
    assert list(result.fit["scenario"]) == ["1A"] and result.fit["runs"].iloc[0] == 1
    runs_before = sorted(p.name for p in (out / "batch" / "runs").iterdir())
    again = calibrate(spec, out, jobs=2, progress=False)  # resumes: the budget is spent, nothing reruns
    assert len(again.trials) == 2 and again.chosen_values == result.chosen_values
    assert sorted(p.name for p in (out / "batch" / "runs").iterdir()) == runs_before
