"""The package's front door (``comc_sim.make_plan``, ``run_scenario``, ``run_batch``, ``load_run``).

The planner against Table IV, and short runs of the real SUMO on the real network, read back
through :func:`comc_sim.load_run` and checked against their own ``summary.json``.
"""

from __future__ import annotations

import doctest
import json
import math
from pathlib import Path
from typing import Any

import pytest

import comc_sim
from comc_sim.config import ConfigError
from comc_sim.planner.inputs import Table4Row, load_paper

PAPER = load_paper()

RUN_S = 600.0
"""Horizon of the CoMC run (s): ten minutes of 2C hold several complete merging cycles."""


@pytest.mark.parametrize("row", PAPER.table4, ids=lambda r: r.name)
def test_make_plan_gives_table_iv(row: Table4Row) -> None:
    plan = comc_sim.make_plan(row.demand.main_vph, row.demand.ramp_vph)
    assert plan.feasible and plan.variant == "tabulated"
    assert plan.n == row.paper.n
    assert abs(plan.v_c_mps * 3.6 - row.paper.v_c_kmh) <= 1.0
    assert abs(plan.d_m - row.paper.d_m) / row.paper.d_m <= 0.03
    assert comc_sim.make_plan(scenario=row.name) == plan  # the scenario file holds Table III and the demand


def test_make_plan_variants_and_its_errors() -> None:
    assert comc_sim.make_plan(1800, 500, variant="printed").n == 13  # docs/planner.md
    assert comc_sim.make_plan(1800, 500, scenario="1A").n == 15  # the given flows win over the file's
    infeasible = comc_sim.make_plan(1800, 1500)
    assert not infeasible.feasible and "1500 veh/h" in infeasible.reason
    with pytest.raises(ConfigError, match="variant 'exact' unknown; allowed: tabulated, printed"):
        comc_sim.make_plan(1800, 500, variant="exact")
    with pytest.raises(ConfigError, match="give main_vph and ramp_vph"):
        comc_sim.make_plan(1800)
    with pytest.raises(ConfigError, match="mainline flow must be positive"):
        comc_sim.make_plan(math.nan, 500)


def test_the_docstring_examples_hold() -> None:
    results = doctest.testmod(comc_sim, optionflags=doctest.ELLIPSIS)
    assert results.attempted >= 4 and results.failed == 0


@pytest.fixture(scope="module")
def comc_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Ten minutes of 2C under the paper's controller, through the front door."""
    out = tmp_path_factory.mktemp("front-door") / "2c-oracle"
    assert comc_sim.run_scenario("2C", "comc-oracle", seed=3, duration_s=RUN_S, out_dir=out) == out
    return out


@pytest.mark.integration
def test_load_run_agrees_with_the_summary(comc_run: Path) -> None:
    run = comc_sim.load_run(comc_run)
    assert run.summary == json.loads((comc_run / "summary.json").read_text())
    s = run.summary
    assert (s["scenario"], s["controller"], s["seed"], s["duration_s"]) == ("2C", "comc-oracle", 3, RUN_S)
    assert run.config["seed"] == 3 and run.config["scenario"]["run"]["duration_s"] == RUN_S
    done = run.vehicles[run.vehicles["completed"]]
    assert len(run.vehicles) == s["vehicles_demanded"] > len(done) == s["vehicles_completed"] > 200
    assert (done["stream"] == "ramp").sum() == s["vehicles_completed_ramp"] > 0
    assert done["delay_s"].mean() == pytest.approx(s["overall_delay_s"], rel=1e-9)
    assert set(run.trajectories["stream"]) == {"main", "ramp"}
    assert run.trajectories["time_s"].between(0.0, RUN_S).all()
    assert len(run.collisions) == s["collisions"]
    assert sorted(run.controller_tables) == ["cycles", "ramp_delays"]  # no raw SUMO table among them
    cycles = run.controller_tables["cycles"]
    assert len(cycles) == s["cycles"] >= 2
    assert set(cycles["planned_n"]) == {comc_sim.make_plan(scenario="2C").n} == {s["plan"]["n"]}
    assert "2C comc-oracle seed 3" in repr(run)


@pytest.mark.integration
def test_run_scenario_writes_the_default_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    run_dir = comc_sim.run_scenario("1A", duration_s=300.0)
    assert run_dir == Path("runs") / "1A-base-s1"
    run = comc_sim.load_run(tmp_path / run_dir)
    assert (run.summary["controller"], run.summary["duration_s"]) == ("base", 300.0)
    assert run.controller_tables == {}
    assert int(run.vehicles["completed"].sum()) == run.summary["vehicles_completed"] > 0


def test_an_unknown_controller_is_named_with_the_registered_ones(tmp_path: Path) -> None:
    registered = r"registered: alinea, base, comc, comc-oracle"
    with pytest.raises(ConfigError, match=rf"controller 'comc-magic': unknown; {registered}"):
        comc_sim.run_scenario("2C", "comc-magic", out_dir=tmp_path / "run")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"seed": -1}, "seed -1: allowed whole numbers"),
        ({"duration_s": math.nan}, "duration_s: nan is not a finite number"),
        ({"duration_s": 0.01}, "shorter than one simulation step"),
        ({"cav_share": 1.5}, r"cav_share 1.5: allowed \[0, 1\]"),
    ],
)
def test_bad_run_inputs_are_clear_errors(kwargs: dict[str, Any], needle: str, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=needle):
        comc_sim.run_scenario("1A", out_dir=tmp_path / "run", **kwargs)
    assert not (tmp_path / "run").exists()


@pytest.mark.integration
def test_load_run_names_what_is_missing(comc_run: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not a finished run folder"):
        comc_sim.load_run(tmp_path)
    (tmp_path / "summary.json").write_text((comc_run / "summary.json").read_text())
    (tmp_path / "config.json").write_text((comc_run / "config.json").read_text())
    with pytest.raises(ConfigError, match=r"vehicles\.parquet: file not found"):
        comc_sim.load_run(tmp_path)


@pytest.mark.integration
def test_run_batch_runs_a_tiny_spec_and_resumes(tmp_path: Path) -> None:
    spec = tmp_path / "tiny.toml"
    spec.write_text('scenarios = ["1A"]\ncontrollers = ["base"]\nseeds = [1]\nduration_s = 300.0\n')
    result = comc_sim.run_batch(spec, tmp_path / "batch", jobs=1, progress=False)
    assert result.ok and result.done == ["1A-base-s1"] and result.skipped == []
    run = comc_sim.load_run(tmp_path / "batch" / "runs" / "1A-base-s1")
    s = run.summary
    assert (s["scenario"], s["controller"], s["duration_s"]) == ("1A", "base", 300.0)
    again = comc_sim.run_batch(str(spec), tmp_path / "batch", jobs=1, progress=False)
    assert again.done == [] and again.skipped == ["1A-base-s1"]
    with pytest.raises(ConfigError, match="jobs 0: must be at least 1"):
        comc_sim.run_batch(spec, tmp_path / "batch", jobs=0)
