"""Simulation scenario files: inheritance, Table IV demand, and errors that name file, key and range."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from comc_sim.config import ConfigError
from comc_sim.corridor.scenario import braking_distance_m, load_scenario
from comc_sim.experiments.spec import load_spec
from comc_sim.planner.inputs import builtin_scenario_dir, load_paper, parse_params, read_toml

TABLE4 = {
    "1A": (1600, 300),
    "1B": (1600, 400),
    "1C": (1600, 500),
    "2A": (1800, 300),
    "2B": (1800, 400),
    "2C": (1800, 500),
}


@pytest.mark.parametrize(("name", "flows"), TABLE4.items())
def test_builtin_scenarios_carry_table_iv_demand(name: str, flows: tuple[int, int]) -> None:
    sc = load_scenario(name)
    assert (sc.demand.main_vph, sc.demand.ramp_vph) == flows
    assert sc.run.duration_s == 7200.0
    assert sc.vehicle.cc0_m == 1.5 and sc.vehicle.cc1_s == 0.9 and sc.vehicle.length_m == 4.37
    assert sc.w99.cc8_mps2 == sc.planner.a_max_mps2 == 2.75


def test_planner_tables_agree_with_paper_toml() -> None:
    data = read_toml(builtin_scenario_dir() / "defaults.toml")
    assert parse_params(data, "defaults.toml") == load_paper().params
    paper = load_paper().params  # Table III; runs add the scenario's ramp for constraint f
    assert load_scenario("2C").planner_params() == dataclasses.replace(paper, ramp_m=700.0)


def _write(tmp_path: Path, body: str) -> Path:
    (tmp_path / "defaults.toml").write_text((builtin_scenario_dir() / "defaults.toml").read_text())
    path = tmp_path / "bad.toml"
    path.write_text('extends = "defaults.toml"\n' + body)
    return path


def test_unknown_key_names_file_and_key(tmp_path: Path) -> None:
    path = _write(tmp_path, "[demand]\nmain_vph = 1600.0\nramp_vph = 300.0\nramp_flow = 3\n")
    with pytest.raises(ConfigError, match=r"bad\.toml \[demand\].*unknown key 'ramp_flow'"):
        load_scenario(path)


def test_negative_flow_names_key_and_range(tmp_path: Path) -> None:
    path = _write(tmp_path, "[demand]\nmain_vph = -5.0\nramp_vph = 300.0\n")
    with pytest.raises(
        ConfigError, match=r"bad\.toml \[demand\]\.main_vph: -5\.0 is out of range; allowed \[0"
    ):
        load_scenario(path)


def test_ramp_too_short_for_braking_plus_waiting(tmp_path: Path) -> None:
    path = _write(tmp_path, "[network]\nramp_m = 300.0\n[demand]\nmain_vph = 1600.0\nramp_vph = 300.0\n")
    defaults = load_scenario("1A")
    need = braking_distance_m(defaults.planner) + defaults.control.max_hold_distance_m
    with pytest.raises(
        ConfigError, match=rf"bad\.toml \[network\] ramp_m = 300 m is too short; allowed ramp_m >= {need:.1f}"
    ):
        load_scenario(path)


def test_unknown_table_and_missing_demand(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="unknown table 'demands'"):
        load_scenario(_write(tmp_path, "[demands]\nmain_vph = 1.0\n"))
    with pytest.raises(ConfigError, match=r"\[demand\]: missing"):
        load_scenario(_write(tmp_path, ""))


def test_border_must_fit_on_the_end_edges(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        "[run]\nborder_m = 450.0\n[network]\ndownstream_m = 400.0\n"
        "[demand]\nmain_vph = 1.0\nramp_vph = 1.0\n",
    )
    with pytest.raises(ConfigError, match=r"\[run\] border_m = 450 m; allowed \[0, 400\) m"):
        load_scenario(path)


def test_unknown_builtin_name() -> None:
    with pytest.raises(ConfigError, match="no built-in scenario"):
        load_scenario("9Z")


def test_shockwave_gap_policy_is_validated_with_file_key_and_allowed_values(tmp_path: Path) -> None:
    demand = "[demand]\nmain_vph = 1600.0\nramp_vph = 300.0\n"
    path = _write(tmp_path, f'[comc]\nshockwave_gap = "sometimes"\n{demand}')
    with pytest.raises(
        ConfigError, match=r"bad\.toml \[comc\]: shockwave_gap = 'sometimes'; allowed strict, paper, off"
    ):
        load_scenario(path)


@pytest.mark.parametrize(
    ("body", "policy"),
    [
        ('shockwave_gap = "paper"', "paper"),
        ("enforce_shockwave_gap = false", "off"),  # the old key still works
        ("enforce_shockwave_gap = true", "strict"),
        ('shockwave_gap = "paper"\nenforce_shockwave_gap = false', "off"),  # the old key wins
    ],
)
def test_shockwave_gap_policy_and_its_old_key(tmp_path: Path, body: str, policy: str) -> None:
    path = _write(tmp_path, f"[comc]\n{body}\n[demand]\nmain_vph = 1600.0\nramp_vph = 300.0\n")
    assert load_scenario(path).comc.shockwave_policy == policy


def test_the_no_tsw_sensitivity_sets_the_policy_off() -> None:
    spec = load_spec("no-tsw")
    assert {t.overrides for t in spec.tasks()} == {(("comc.shockwave_gap", "off"),)}
    assert load_scenario("2C", overrides=spec.overrides).comc.shockwave_policy == "off"
