"""The benefit map: grid, cell scenarios, aggregation against hand-made numbers."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.config import ConfigError
from comc_sim.corridor.scenario import load_scenario
from comc_sim.experiments.benefit_map import (
    cell_name,
    load_map_spec,
    map_batches,
    split_cells,
    variant_runs,
    with_fallback_runs,
    write_cell_scenarios,
)
from comc_sim.experiments.map_table import aggregate_map, cell_marks, storage_mark
from comc_sim.planner.model import plan_for

GRID = "main_vph = [1200.0, 2400.0, 200.0]\nramp_vph = [200.0, 800.0, 100.0]\n"


def write(path: Path, body: str) -> Path:
    path.write_text(body)
    return path


def test_grid_cells_and_batch(tmp_path: Path) -> None:
    spec = load_map_spec(
        write(tmp_path / "m.toml", GRID + 'seeds = [1, 2, 3]\nbehaviours = ["calibrated", "sumo-default"]\n')
    )
    assert spec.mains == [1200.0, 1400.0, 1600.0, 1800.0, 2000.0, 2200.0, 2400.0] and len(spec.ramps) == 7
    cells = write_cell_scenarios(spec, tmp_path / "map")
    assert len(cells) == 49 and cells[0].stem == cell_name(1200.0, 200.0) == "m1200-r200"
    sc = load_scenario(cells[-1])
    assert (sc.demand.main_vph, sc.demand.ramp_vph) == (2400.0, 800.0) and sc.run.step_length_s == 0.1
    # Fig. 6: 14 of the 49 cells lie above the largest ramp flow a plan serves (1400: 800; 2400: 500-800);
    # the ramp's storage (constraint f) leaves 9 more without a plan, 2000 + 500 among them
    _feasible, infeasible = split_cells(cells)
    stems = [c.stem for c in infeasible]
    assert len(infeasible) == 23 and {cell_name(2400.0, 500.0), cell_name(2000.0, 500.0)} <= set(stems)
    tasks = [t for b in map_batches(spec, cells) for t in b.tasks()]
    assert len(tasks) == 26 * 2 * 2 * 3 + 23 * 2 * 3 + 1  # infeasible cells: base only, plus one check


def test_a_maps_set_keys_reach_its_plans_and_runs(tmp_path: Path) -> None:
    """``[set]`` in a map spec is set in every cell: the paper's model (no constraint f) plans 2000 + 500."""
    body = GRID + 'seeds = [1]\n\n[set]\n"planner.ramp_storage" = false\n'
    spec = load_map_spec(write(tmp_path / "m.toml", body))
    assert spec.overrides == (("planner.ramp_storage", False),)
    cells = write_cell_scenarios(spec, tmp_path / "map")
    _feasible, infeasible = split_cells(cells, spec.courtesy, spec.overrides)
    assert len(infeasible) == 14 and cell_name(2000.0, 500.0) not in [c.stem for c in infeasible]
    tasks = [t for b in map_batches(spec, cells) for t in b.tasks()]
    assert all(("planner.ramp_storage", False) in t.overrides for t in tasks)
    with pytest.raises(ConfigError, match=r"m\.toml \[set\]: 'plan\.x': unknown table 'plan'"):
        load_map_spec(write(tmp_path / "m.toml", GRID + '[set]\n"plan.x" = 1\n'))
    with pytest.raises(ConfigError, match=r"m\.toml \[set\]: 'demand\.ramp_vph' is the map's own"):
        load_map_spec(write(tmp_path / "m.toml", GRID + '[set]\n"demand.ramp_vph" = 300.0\n'))
    with pytest.raises(ConfigError, match=r"m\.toml \[set\]: .*ramp_storage.*true or false"):
        load_map_spec(write(tmp_path / "m.toml", GRID + '[set]\n"planner.ramp_storage" = 2\n'))


def test_a_two_lane_cell_is_marked_f_where_no_courtesy_flow_leaves_a_ramp_plan(tmp_path: Path) -> None:
    from comc_sim.controllers import lane_plan
    from comc_sim.experiments.benefit_map import _storage_marks

    spec = load_map_spec(write(tmp_path / "m.toml", TWO_LANE_GRID + "courtesy = [true, false]\n"))
    cells = write_cell_scenarios(spec, tmp_path / "map")
    plan = lane_plan(load_scenario(next(c for c in cells if c.stem == "m3600-r700")), courtesy=True)
    # the merge plan's reason is the last courtesy flow's; the lane plan's names constraint f
    assert "constraint f" in plan.reason and storage_mark(plan.merge, plan.reason) == "no plan"
    assert storage_mark(plan.merge) == ""  # the merge plan's own reason does not name f
    marks = _storage_marks(spec, cells, "courtesy=true")
    assert marks[(3600.0, 700.0)] == "no plan" and marks[(3600.0, 500.0)] == ""


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (GRID.replace("2400.0", "1000.0"), r"main_vph = \[1200\.0, 1000\.0"),
        (GRID.replace("200.0]", "0.0]"), r"allowed \[first, last, step\]"),
        (GRID + 'behaviours = ["x"]\n', r"m\.toml: behaviours: behaviour 'x': no such profile"),
        ("main_vph = [1200.0, 2400.0, 200.0]\n", r"ramp_vph: missing"),
    ],
)  # fmt: skip
def test_bad_map_specs(tmp_path: Path, body: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_map_spec(write(tmp_path / "m.toml", body))


def _run(
    controller: str, seed: int, overall: float, section_tt: float, active: bool = True
) -> dict[str, object]:
    return {
        "behaviour": "p", "main_vph": 1800.0, "ramp_vph": 500.0, "controller": controller, "seed": seed,
        "overall_delay_s": overall, "mainline_delay_s": overall + 1.0, "ramp_delay_s": overall - 1.0,
        "mainline_section_travel_time_s": section_tt, "mainline_ideal_time_s": 76.2,
        "throughput_vph": 2000.0 + seed, "collisions": 0, "teleports": seed - 1, "emergency_brakes": 1,
        "comc_active": active if controller == "comc-oracle" else None,
        "vehicles_demanded_ramp": 100,
        "vehicles_completed_ramp": 90 if controller == "base" else 40 + 10 * seed,
    }  # fmt: skip


def test_aggregation_by_hand() -> None:
    runs = pd.DataFrame(
        [
            _run("base", 1, 100.0, 152.4),  # 120 * 76.2 / 152.4 = 60 km/h
            _run("base", 2, 200.0, 152.4),
            _run("base", 3, 999.0, 76.2),  # no CoMC run with seed 3: left out
            _run("comc-oracle", 1, 20.0, 80.0),
            _run("comc-oracle", 2, 40.0, 80.0),
        ]
    )
    row = aggregate_map(runs, v_o_kmh=120.0, v_crit_kmh=75.0).iloc[0]
    assert row["seeds"] == 2
    assert row["base_overall_delay_s"] == pytest.approx(150.0) and row[
        "comc_overall_delay_s"
    ] == pytest.approx(30.0)
    assert row["change_overall_delay_s"] == pytest.approx(-120.0)
    assert row["change_overall_delay_pct"] == pytest.approx(-80.0)
    assert row["base_mainline_speed_kmh"] == pytest.approx(60.0) and bool(row["base_breakdown"])
    assert bool(row["plan_feasible"]) and row["base_teleports"] == 1 and row["comc_emergency_brakes"] == 2
    # CoMC served 50 + 60 of 200 demanded ramp vehicles: 0.55, not a stall; base 180 of 200
    assert row["comc_ramp_served"] == pytest.approx(0.55) and row["base_ramp_served"] == pytest.approx(0.9)
    assert not bool(row["comc_stalls"])
    stalled = aggregate_map(runs.assign(vehicles_completed_ramp=0), v_o_kmh=120.0, v_crit_kmh=75.0).iloc[0]
    assert bool(stalled["comc_stalls"])
    assert math.isnan(row["comc_ramp_backlog_pct"])  # runs made before the ramp's backlog was counted
    waiting = runs.assign(insertion_backlog_ramp=[0, 1, 0, 4, 6])  # CoMC: 10 of 200 still waiting at the end
    row = aggregate_map(waiting, v_o_kmh=120.0, v_crit_kmh=75.0).iloc[0]
    assert row["comc_ramp_backlog_pct"] == pytest.approx(5.0)
    assert row["base_ramp_backlog_pct"] == pytest.approx(0.5)
    assert cell_marks(row) == "bq"  # base breaks down; CoMC leaves 5 % waiting
    row["comc_ramp_backlog_pct"], row["storage"] = 4.9, "binds"
    assert cell_marks(row) == "bf"
    fast = runs.assign(mainline_section_travel_time_s=100.0, comc_active=[None, None, None, False, True])
    row = aggregate_map(fast, v_o_kmh=120.0, v_crit_kmh=75.0).iloc[0]
    assert row["base_mainline_speed_kmh"] == pytest.approx(91.44) and not bool(row["base_breakdown"])
    assert not bool(row["plan_feasible"])  # one CoMC run fell back to base


def test_the_ramps_storage_is_marked_where_it_binds_or_leaves_no_plan() -> None:
    from comc_sim.planner.inputs import default_params

    stored = dataclasses.replace(default_params(), ramp_m=700.0)
    assert storage_mark(plan_for(stored, 2200.0, 400.0)) == "binds"  # n = 14 with a shorter d
    assert storage_mark(plan_for(stored, 2000.0, 500.0)) == "no plan"  # n = 21 needs 42 places
    assert storage_mark(plan_for(stored, 1800.0, 500.0)) == ""  # 2C: 34.4 places for 30
    assert storage_mark(plan_for(stored, 2400.0, 800.0)) == ""  # above Fig. 6's curve without f too


def test_infeasible_cells_take_the_base_run_as_comc() -> None:
    runs = pd.DataFrame([_run("base", 1, 100.0, 152.4), _run("base", 2, 200.0, 152.4)]).assign(run=["a", "b"])
    filled = with_fallback_runs(runs)
    comc = filled[filled["controller"] == "comc-oracle"]
    assert len(comc) == 2 and not comc["comc_active"].astype(bool).any()
    row = aggregate_map(filled, v_o_kmh=120.0, v_crit_kmh=75.0).iloc[0]
    assert row["change_overall_delay_s"] == 0.0 and not bool(row["plan_feasible"])
    oracle = [_run("comc-oracle", 1, 20.0, 80.0), _run("comc-oracle", 2, 40.0, 80.0)]
    real = pd.concat([runs, pd.DataFrame(oracle)])
    assert len(with_fallback_runs(real)) == 4  # a cell with real CoMC runs is left alone


TWO_LANE_GRID = (
    "main_vph = [3600.0, 4400.0, 800.0]\nramp_vph = [500.0, 700.0, 200.0]\nseeds = [1]\n"
    'base_scenario = "2L-2C.toml"\nbehaviours = ["calibrated"]\n'
)


def test_a_two_lane_map_runs_comc_with_and_without_courtesy_against_one_base(tmp_path: Path) -> None:
    spec = load_map_spec(write(tmp_path / "m.toml", TWO_LANE_GRID + "courtesy = [true, false]\n"))
    cells = write_cell_scenarios(spec, tmp_path / "map")
    sc = load_scenario(cells[0])
    assert sc.network.main_lanes == 2 and sc.demand.depart_speed == "desired"  # 2L-2C's keys
    # the ramp's storage (constraint f) leaves only 3600 + 500 a merge-lane plan
    feasible, infeasible = split_cells(cells, spec.courtesy)
    assert [c.stem for c in feasible] == ["m3600-r500"] and len(infeasible) == 3
    keys = [t.key for b in map_batches(spec, cells) for t in b.tasks()]
    assert "m3600-r500-calibrated-base-s1" in keys
    for courtesy in ("true", "false"):
        assert f"m3600-r500-courtesy={courtesy}-calibrated-comc-oracle-s1" in keys
    assert len(keys) == 4 + 1 * 2 + 1  # base everywhere, CoMC twice in the feasible cell, one check run
    # the paper's model: 4400 + 700 has no plan with or without courtesy; 3600 + 700 only with courtesy
    paper = TWO_LANE_GRID + 'courtesy = [true, false]\n[set]\n"planner.ramp_storage" = false\n'
    spec = load_map_spec(write(tmp_path / "m.toml", paper))
    feasible, infeasible = split_cells(cells, spec.courtesy, spec.overrides)
    assert [c.stem for c in infeasible] == ["m4400-r700"] and "m3600-r700" in [c.stem for c in feasible]


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (GRID + "courtesy = [true, false]\n", r"one-lane base scenario 'defaults\.toml'.*= \[true\]"),
        (TWO_LANE_GRID + "courtesy = [true, true]\n", r"allowed \[true\], \[false\] or \[true, false\]"),
    ],
)  # fmt: skip
def test_courtesy_variants_need_more_lanes_and_no_repeats(tmp_path: Path, body: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_map_spec(write(tmp_path / "m.toml", body))


def test_each_courtesy_variant_is_its_own_map_against_the_same_base_runs() -> None:
    runs = pd.DataFrame(
        [
            _run("base", 1, 10.0, 80.0) | {"axes": ""},
            _run("comc-oracle", 1, 20.0, 80.0) | {"axes": "courtesy=true"},
            _run("comc-oracle", 1, 30.0, 80.0) | {"axes": "courtesy=false"},
            _run("comc-oracle", 1, 10.0, 80.0, active=False) | {"axes": "", "main_vph": 4400.0},  # check run
        ]
    )
    parts = dict(variant_runs(runs))
    assert sorted(parts) == ["courtesy=false", "courtesy=true"]
    on = aggregate_map(parts["courtesy=true"], v_o_kmh=120.0, v_crit_kmh=75.0)
    off = aggregate_map(parts["courtesy=false"], v_o_kmh=120.0, v_crit_kmh=75.0)
    assert on.iloc[0]["change_overall_delay_s"] == 10.0 and off.iloc[0]["change_overall_delay_s"] == 20.0
    assert dict(variant_runs(runs.iloc[:2].assign(axes="")))[""].shape[0] == 2  # a one-variant map


def test_the_map_figure_draws_its_marks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from matplotlib.axes import Axes

    from comc_sim.plots.benefit_map import plot_benefit_map

    drawn: list[str] = []
    text = Axes.text

    def recorded(ax: Axes, x: float, y: float, s: str, *args: object, **kwargs: object) -> object:
        drawn.append(s)
        return text(ax, x, y, s, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(Axes, "text", recorded)
    runs = pd.DataFrame([_run("base", 1, 100.0, 152.4), _run("comc-oracle", 1, 20.0, 80.0)])
    row = aggregate_map(runs.assign(insertion_backlog_ramp=[0, 9]), v_o_kmh=120.0, v_crit_kmh=75.0)
    table = pd.concat([row, row.assign(ramp_vph=600.0, comc_ramp_backlog_pct=0.0)], ignore_index=True)
    out = plot_benefit_map(table.assign(panel="p", marks=["bfq", "b"]), None, tmp_path / "map.png")
    assert out.stat().st_size > 10_000 and drawn.count("-80") == 2 and drawn.count("fq") == 1
