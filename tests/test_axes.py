"""Scenario keys set over a file: ``--set``, a spec's ``[set]`` and its ``[axes]``."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from comc_sim.cli import app
from comc_sim.config import ConfigError
from comc_sim.corridor.scenario import load_scenario, parse_override
from comc_sim.experiments.batch import run_batch
from comc_sim.experiments.report import load_runs
from comc_sim.experiments.spec import load_spec


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("demand.cav_share=0.4", ("demand.cav_share", 0.4)),
        ("comc.shockwave_gap=off", ("comc.shockwave_gap", "off")),
        ('comc.shockwave_gap="paper"', ("comc.shockwave_gap", "paper")),
        ("comc.anticipate=false", ("comc.anticipate", False)),
        ("comc.extra_members = 0", ("comc.extra_members", 0)),
    ],
)
def test_an_assignment_reads_its_value_as_toml_else_as_a_word(
    text: str, expected: tuple[str, object]
) -> None:
    assert parse_override(text) == expected


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("demand.cav_share", "expected section.key=value"),
        ("cav_share=0.4", "expected section.key"),
        ("traffic.cav_share=0.4", "unknown table 'traffic'"),
        ("demand.cav.share=0.4", "expected section.key"),
    ],
)
def test_a_malformed_assignment_is_refused(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_override(text)


def test_an_override_is_validated_as_the_file_s_own_key_would_be() -> None:
    with pytest.raises(
        ConfigError, match=r"2C.toml with demand.cav_share=1.5 \[demand\]\.cav_share.*allowed"
    ):
        load_scenario("2C", overrides=[("demand.cav_share", 1.5)])
    with pytest.raises(ConfigError, match="unknown key 'cav_shares'; allowed keys are"):
        load_scenario("2C", overrides=[("demand.cav_shares", 0.5)])
    with pytest.raises(ConfigError, match="expected a string"):
        load_scenario("2C", overrides=[("comc.shockwave_gap", 3)])


def test_an_override_wins_over_the_file_and_the_behaviour_profile() -> None:
    base = load_scenario("2C")
    chosen = load_scenario("2C", overrides=[("lane_change.lc_assertive", 1.5), ("demand.ramp_vph", 400.0)])
    assert base.lane_change.lc_assertive != 1.5
    assert chosen.lane_change.lc_assertive == 1.5
    assert chosen.demand.ramp_vph == 400.0
    assert chosen.overrides == (("lane_change.lc_assertive", 1.5), ("demand.ramp_vph", 400.0))
    resolved = chosen.resolved()["overrides"]
    assert list(resolved) == [("lane_change.lc_assertive", 1.5), ("demand.ramp_vph", 400.0)]


def write_spec(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(body)
    return path


def test_axes_make_the_product_grid_and_name_each_run(tmp_path: Path) -> None:
    spec = load_spec(
        write_spec(
            tmp_path,
            'scenarios = ["1A", "2C"]\ncontrollers = ["base"]\nseeds = 2\n'
            '[axes]\n"demand.cav_share" = [0.5, 1.0]\n"comc.shockwave_gap" = ["paper", "off"]\n'
            '[set]\n"comc.extra_members" = 0\n',
        )
    )
    tasks = spec.tasks()
    assert len(tasks) == 2 * 2 * 2 * 2
    assert tasks[0].key == "1A-cav_share=0.5-shockwave_gap=paper-base-s1"
    assert tasks[0].overrides == (
        ("comc.extra_members", 0),
        ("demand.cav_share", 0.5),
        ("comc.shockwave_gap", "paper"),
    )
    assert len({t.key for t in tasks}) == len(tasks)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('[axes]\n"demand.cav_share" = [0.5, 1.5]\n', r"cav_share=1.5.*allowed \[0.0, 1.0\]"),
        ('[axes]\n"demand.cav_share" = []\n', "non-empty list"),
        ('[axes]\n"demand.cav_share" = [0.5, 0.5]\n', "values repeat"),
        ('[axes]\n"traffic.x" = [1]\n', "unknown table 'traffic'"),
        ('[set]\n"comc.no_such_key" = 1\n', "unknown key 'no_such_key'"),
        ("axis = 3\n", "unknown key 'axis'"),
    ],
)
def test_a_bad_axis_or_set_is_refused_naming_the_file_and_key(
    tmp_path: Path, body: str, message: str
) -> None:
    path = write_spec(tmp_path, 'scenarios = ["2C"]\n' + body)
    with pytest.raises(ConfigError, match=message) as caught:
        load_spec(path)
    assert str(path) in str(caught.value)


def test_the_built_in_experiments_express_their_variants_as_axes_and_sets() -> None:
    assert load_spec("mixed").axes == (("demand.cav_share", (0.2, 0.4, 0.6, 0.8, 0.9, 1.0)),)
    assert dict(load_spec("mixed-any-share").overrides) == {"comc.min_cav_share": 0.0}
    assert load_spec("shockwave-gap").axes == (("comc.shockwave_gap", ("strict", "paper", "off")),)
    first = load_spec("first-design").overrides
    assert dict(first) == {
        "comc.shockwave_gap": "strict",
        "comc.anticipate": False,
        "comc.hold_formed_queue": False,
    }


@pytest.mark.integration
def test_a_set_run_is_the_run_of_a_file_that_sets_the_same_key(tmp_path: Path) -> None:
    variant = tmp_path / "2B-cav20.toml"
    defaults = Path(load_scenario("2B").source)
    variant.write_text(f'extends = "{defaults}"\nname = "2B-cav20"\n\n[demand]\ncav_share = 0.2\n')
    runner = CliRunner()
    for name, args in (("file", [str(variant)]), ("set", ["2B", "--set", "demand.cav_share=0.2"])):
        command = ["run", *args, "--controller", "alinea", "--duration", "300", "--out", str(tmp_path / name)]
        done = runner.invoke(app, [*command, "--no-progress"])
        assert done.exit_code == 0, done.output
    for table in ("vehicles", "trajectories"):
        pd.testing.assert_frame_equal(
            pd.read_parquet(tmp_path / "file" / f"{table}.parquet"),
            pd.read_parquet(tmp_path / "set" / f"{table}.parquet"),
        )
    config = json.loads((tmp_path / "set" / "config.json").read_text())
    assert config["scenario"]["overrides"] == [["demand.cav_share", 0.2]]


@pytest.mark.integration
def test_a_batch_over_an_axis_records_each_value(tmp_path: Path) -> None:
    spec = load_spec(
        write_spec(
            tmp_path,
            'scenarios = ["2C"]\ncontrollers = ["base"]\nseeds = [1]\nduration_s = 120.0\n'
            '[axes]\n"demand.ramp_vph" = [200.0, 400.0]\n',
        )
    )
    result = run_batch(spec, tmp_path / "batch", jobs=2, progress=False)
    assert sorted(result.done) == ["2C-ramp_vph=200-base-s1", "2C-ramp_vph=400-base-s1"]
    runs = load_runs(tmp_path / "batch").sort_values("run")
    assert list(runs["scenario"]) == ["2C-ramp_vph=200", "2C-ramp_vph=400"]
    for key, ramp in (("2C-ramp_vph=200-base-s1", 200.0), ("2C-ramp_vph=400-base-s1", 400.0)):
        folder = tmp_path / "batch" / "runs" / key
        assert json.loads((folder / "task.json").read_text())["axes"] == [["demand.ramp_vph", ramp]]
        assert json.loads((folder / "config.json").read_text())["scenario"]["demand"]["ramp_vph"] == ramp


def test_a_set_profile_array_is_validated_like_the_file_s(tmp_path: Path) -> None:
    body = 'scenarios = ["2C"]\n[set]\n"demand.main_profile" = [[0.0, 1600.0], [3600.0, 1800.0]]\n'
    spec = load_spec(write_spec(tmp_path, body))
    assert spec.overrides == (("demand.main_profile", [[0.0, 1600.0], [3600.0, 1800.0]]),)
    bad = write_spec(tmp_path, 'scenarios = ["2C"]\n[set]\n"demand.main_profile" = [[0.0, -5.0]]\n')
    with pytest.raises(ConfigError, match="main_profile"):
        load_spec(bad)


@pytest.mark.integration
def test_a_batch_refuses_to_resume_into_runs_made_with_other_settings(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path, 'scenarios = ["2C"]\ncontrollers = ["base"]\nduration_s = 60.0\n'))
    assert run_batch(spec, tmp_path / "batch", jobs=1, progress=False).done == ["2C-base-s1"]
    other = spec.with_overrides([("demand.ramp_vph", 100.0)])
    with pytest.raises(ConfigError, match="2C-base-s1: made with overrides = \\[\\], this batch asks for"):
        run_batch(other, tmp_path / "batch", jobs=1, progress=False)
    assert run_batch(spec, tmp_path / "batch", jobs=1, progress=False).skipped == ["2C-base-s1"]


def test_the_command_line_refuses_a_bad_assignment_before_running(tmp_path: Path) -> None:
    done = CliRunner().invoke(app, ["run", "2C", "--set", "demand.cav_share=2", "--out", str(tmp_path / "r")])
    assert done.exit_code != 0
    assert "demand.cav_share" in done.output and "allowed" in done.output
    assert not (tmp_path / "r").exists()
