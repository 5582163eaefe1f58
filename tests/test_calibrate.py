"""``comc calibrate``: spec errors, the loss by hand, a tiny real study that resumes."""

from __future__ import annotations

import math
from pathlib import Path

import optuna
import pandas as pd
import pytest

from comc_sim.config import ConfigError
from comc_sim.corridor.behaviour import load_behaviour
from comc_sim.experiments.calibrate import LossSpec, calibrate, load_calibration_spec, loss_terms, profile_id
from comc_sim.experiments.report import load_paper_results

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
    (HEAD + PARAM + "[loss]\nunsafe_weight = -1.0\n", r"\[loss\]\.unsafe_weight: -1\.0 is out of range"),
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


def test_loss_by_hand() -> None:
    results = pd.DataFrame(
        [
            {"scenario": "1A", "mainline_delay_s": 1.02, "ramp_delay_s": 15.73, "throughput_vph": 1900.0,
             "collisions": 0, "teleports": 0, "emergency_brakes": 4, "runs": 2},
            {"scenario": "2C", "mainline_delay_s": 45.0, "ramp_delay_s": 72.81, "throughput_vph": 2228.5,
             "collisions": 1, "teleports": 1, "emergency_brakes": 0, "runs": 2},
        ]
    )  # fmt: skip
    terms = loss_terms(results, load_paper_results(), LossSpec())
    expected_delay = math.log((45.0 + 5.0) / (235.72 + 5.0)) ** 2  # 1A and 2C ramp hit the paper exactly
    assert terms["delay"] == pytest.approx(expected_delay)
    assert terms["throughput"] == pytest.approx(1.0)  # 100 veh/h above 2128.5, scale 100
    assert terms["unsafe"] == pytest.approx(2 / 4) and terms["emergency"] == pytest.approx(0.02 * 4 / 4)
    assert terms["loss"] == pytest.approx(expected_delay + 1.0 + 0.5 + 0.02)


def test_profile_id_is_stable() -> None:
    assert profile_id({"a": 1.0, "b": 2.5}) == profile_id({"b": 2.5, "a": 1.0})
    assert profile_id({"a": 1.0}) != profile_id({"a": 1.01})


@pytest.mark.integration
def test_tiny_calibration_writes_profile_fit_and_figure_and_resumes(tmp_path: Path) -> None:
    spec = load_calibration_spec(write(tmp_path / "c.toml", HEAD + PARAM))
    out = tmp_path / "study"
    out.mkdir()
    # A trial left RUNNING, as kill -9 leaves it: it is failed and asked again with the same value.
    killed = optuna.create_study(study_name="t", storage=f"sqlite:///{out / 'optuna.db'}").ask()
    killed_value = killed.suggest_float("lane_change.lc_assertive", 1.0, 2.0, step=0.01)
    result = calibrate(spec, out, jobs=2, progress=False)
    assert len(result.trials) == 2 and result.trials["trial"].tolist() == [1, 2]
    assert result.trials["lane_change.lc_assertive"].iloc[0] == killed_value
    profile = load_behaviour(str(out / "t.toml"))
    assert 1.0 <= profile.lane_change["lc_assertive"] <= 2.0
    assert profile.lane_change["lc_cooperative"] == 1.0  # the base profile's other keys are kept
    assert (out / "convergence.png").stat().st_size > 0 and (out / "fit.md").is_file()
    assert list(result.fit["scenario"]) == ["1A"] and result.fit["runs"].iloc[0] == 1
    runs_before = sorted(p.name for p in (out / "batch" / "runs").iterdir())
    again = calibrate(spec, out, jobs=2, progress=False)  # resumes: the budget is spent, nothing reruns
    assert len(again.trials) == 2 and again.best_values == result.best_values
    assert sorted(p.name for p in (out / "batch" / "runs").iterdir()) == runs_before
