"""Driver-behaviour profiles: loading, errors, reaching the vType, the batch axis."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from comc_sim.config import ConfigError
from comc_sim.controllers import BaseController
from comc_sim.corridor.behaviour import builtin_behaviours, load_behaviour
from comc_sim.corridor.demand import vtype_xml
from comc_sim.corridor.drivers import LaneChangeSpec, W99Spec
from comc_sim.corridor.scenario import load_scenario
from comc_sim.experiments.spec import BatchSpec, RunTask, load_spec
from comc_sim.planner.inputs import builtin_scenario_dir
from comc_sim.sim.runner import simulate


def write(path: Path, body: str) -> Path:
    path.write_text(body)
    return path


def test_builtin_profiles_load() -> None:
    assert {"sumo-default", "calibrated"} <= set(builtin_behaviours())
    for name in builtin_behaviours():
        assert load_behaviour(name).description


def test_sumo_default_is_exactly_the_first_settings() -> None:
    """sumo-default reproduces the [lane_change] and [w99] tables the testbed started with."""
    sc = load_scenario("2C", "sumo-default")
    assert sc.behaviour == "sumo-default"
    assert sc.lane_change == LaneChangeSpec(lc_speed_gain=0.0, lc_keep_right=0.0)
    assert sc.w99 == W99Spec(cc8_mps2=2.75, decel_mps2=2.75)
    assert "lcCooperativeHelpTime" not in vtype_xml(sc, "main")


BAD_PROFILES = [
    ('colour = "red"\n', r"p\.toml: unknown key 'colour'"),
    (
        "[lane_change]\nlc_cooperative = 1.5\n",
        r"p\.toml \[lane_change\]\.lc_cooperative: 1\.5 is out of range; allowed \[0\.0, 1\.0\]",
    ),
    ("[lane_change]\nlc_assertive = 0\n", r"lc_assertive: 0\.0 is out of range; allowed \(0\.0, 100\.0\]"),
    (
        "[lane_change]\nlc_cooperative_help_time_s = -1\n",
        r"lc_cooperative_help_time_s: -1\.0 is out of range",
    ),
    ("[lane_change]\nlc_coop = 0.5\n", r"\[lane_change\]: unknown key 'lc_coop'"),
    ('[lane_change]\nlc_sigma = "low"\n', r"lc_sigma: expected a number"),
    ("[w99]\ncc1_s = 1.0\n", r"p\.toml \[w99\]\.cc1_s: not a profile key \(Table III"),
    ("[w99]\ndecel_mps2 = 4.5\n", r"\[w99\]\.decel_mps2: not a profile key"),
    ("[w99]\ncc2_m = 80.0\n", r"\[w99\]\.cc2_m: 80\.0 is out of range; allowed \[0\.0, 50\.0\] m"),
    ("lane_change = 3\n", r"p\.toml: lane_change: expected a table"),
]


@pytest.mark.parametrize(("body", "message"), BAD_PROFILES)
def test_bad_profiles_name_file_key_and_range(tmp_path: Path, body: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_behaviour(str(write(tmp_path / "p.toml", body)))


def test_unknown_profile_name_lists_the_builtins() -> None:
    with pytest.raises(
        ConfigError, match=r"'calibratd': no such profile; built-in: calibrated, calibrated-v1, sumo-default"
    ):
        load_scenario("1A", "calibratd")


def test_scenario_behaviour_key(tmp_path: Path) -> None:
    write(tmp_path / "shy.toml", 'description = "x"\n[lane_change]\nlc_cooperative = 0.25\n')
    parent = builtin_scenario_dir() / "defaults.toml"
    sc_file = write(
        tmp_path / "s.toml",
        f'extends = "{parent}"\nbehaviour = "shy.toml"\n[demand]\nmain_vph = 1000.0\nramp_vph = 100.0\n',
    )
    sc = load_scenario(sc_file)
    assert sc.behaviour == "shy" and sc.lane_change.lc_cooperative == 0.25
    assert load_scenario(sc_file, "sumo-default").lane_change.lc_cooperative == 1.0  # the run's choice wins
    bad = write(
        tmp_path / "b.toml",
        f'extends = "{parent}"\nbehaviour = 3\n[demand]\nmain_vph = 1.0\nramp_vph = 1.0\n',
    )
    with pytest.raises(ConfigError, match=r"b\.toml: behaviour: expected a profile name"):
        load_scenario(bad)


def test_profile_reaches_the_vtype_of_both_streams(tmp_path: Path) -> None:
    profile = write(
        tmp_path / "p.toml",
        "[lane_change]\nlc_cooperative = 0.3\nlc_assertive = 1.7\nlc_cooperative_help_time_s = 42.0\n"
        "[w99]\ncc2_m = 6.5\n",
    )
    sc = load_scenario("1A", str(profile))
    for stream in ("main", "ramp"):
        xml = vtype_xml(sc, stream)
        for attr in ('lcCooperative="0.3"', 'lcAssertive="1.7"', 'lcCooperativeHelpTime="42.0"', 'cc2="6.5"'):
            assert attr in xml
        assert 'cc1="0.9"' in xml and 'decel="2.75"' in xml  # Table III untouched


def test_batch_behaviours_axis_is_in_the_run_key(tmp_path: Path) -> None:
    spec = load_spec(
        write(
            tmp_path / "b.toml",
            'scenarios = ["1A"]\nbehaviours = ["sumo-default", "calibrated"]\nseeds = 2\n',
        )
    )
    keys = [t.key for t in spec.tasks()]
    assert len(keys) == 8 and len(set(keys)) == 8
    assert "1A-sumo-default-base-s1" in keys and "1A-calibrated-comc-oracle-s2" in keys
    default = BatchSpec(scenarios=("2C",), seeds=(3,))
    assert [t.key for t in default.tasks()] == ["2C-base-s3", "2C-comc-oracle-s3"]
    assert RunTask("x/1B.toml", "base", 4, behaviour="/a/shy.toml").key == "1B-shy-base-s4"
    with pytest.raises(ConfigError, match=r"b2\.toml: behaviours: behaviour 'nope': no such profile"):
        load_spec(write(tmp_path / "b2.toml", 'scenarios = ["1A"]\nbehaviours = ["nope"]\n'))


@pytest.mark.integration
def test_run_records_its_profile(tmp_path: Path) -> None:
    sc = load_scenario("1A", "calibrated").with_duration(30.0)
    summary = simulate(sc, BaseController(), 1, tmp_path)
    config = json.loads((tmp_path / "config.json").read_text())
    assert summary["behaviour"] == "calibrated" and config["scenario"]["behaviour"] == "calibrated"
    assert (
        config["scenario"]["lane_change"]["lc_cooperative"]
        == load_behaviour("calibrated").lane_change["lc_cooperative"]
    )
    assert f'lcCooperative="{sc.lane_change.lc_cooperative}"' in (tmp_path / "routes.rou.xml").read_text()
