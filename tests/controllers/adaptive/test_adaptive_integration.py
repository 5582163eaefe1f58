"""The adaptive controller on the real SUMO (short horizons): loops, estimates, plan trace, the off mode.

Most of them run CoMC against uncontrolled merging (``off_mode = "base"``), as results/adaptive does.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.config import ConfigError
from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.adaptive import AdaptiveCoMCController
from comc_sim.controllers.adaptive.activation import BenefitMap
from comc_sim.corridor.demand import arrivals
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.runner import simulate

pytestmark = pytest.mark.integration

UNCONTROLLED = [("adaptive.off_mode", "base")]


@pytest.fixture(scope="module")
def run_2c(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, object], pd.DataFrame, Path]:
    out = tmp_path_factory.mktemp("adaptive-2c")
    sc = load_scenario("2C", overrides=UNCONTROLLED).with_duration(900.0)
    summary = simulate(sc, CONTROLLERS["comc"](sc, 2), 2, out)
    return summary, pd.read_parquet(out / "plan_trace.parquet"), out


def test_the_loops_are_on_the_mainline_and_the_ramp(
    run_2c: tuple[dict[str, object], pd.DataFrame, Path],
) -> None:
    xml = (run_2c[2] / "detectors.add.xml").read_text()
    assert '<inductionLoop id="adaptive_main" lane="main_up_0" pos="500.000" period="60"' in xml
    assert '<inductionLoop id="adaptive_ramp" lane="ramp_0" pos="10.000" period="60"' in xml


def test_the_estimates_count_the_vehicles_that_passed(
    run_2c: tuple[dict[str, object], pd.DataFrame, Path],
) -> None:
    """The 300 s estimates at 600.5 s against the demanded vehicles of [300, 600) s.

    The ramp loop is 10 m past the entry (about 1 s), the mainline loop 500 m (15 s at 120 km/h).
    """
    _, trace, _ = run_2c
    row = trace[trace["t_s"] == 600.5].iloc[0]
    demand = arrivals(load_scenario("2C").with_duration(900.0), 2)
    ramp = sum(a.stream == "ramp" and 299.0 <= a.depart_s < 599.0 for a in demand)
    main = sum(a.stream == "main" and 285.0 <= a.depart_s < 585.0 for a in demand)
    assert row["ramp_est_vph"] * 300 / 3600 == pytest.approx(ramp, abs=2)
    assert row["main_est_vph"] * 300 / 3600 == pytest.approx(main, abs=4)
    assert row["main_speed_kmh"] > 100.0


def test_comc_switches_on_at_2c_and_runs_safely(run_2c: tuple[dict[str, object], pd.DataFrame, Path]) -> None:
    summary, trace, out = run_2c
    assert trace["t_s"].iloc[0] == 180.5 and trace["t_s"].diff().dropna().eq(60.0).all()
    assert (trace["mode"] == "active").any() and summary["adaptive"] is True and summary["comc_active"]
    assert summary["cycles"] > 0
    assert summary["collisions"] == 0 and summary["teleports"] == 0 and summary["emergency_brakes"] == 0
    assert json.loads((out / "summary.json").read_text())["adaptive_switches"] >= 1


@pytest.mark.parametrize("off_mode", ["base", "virtual-platoon"])
def test_at_1a_it_stays_off_and_the_run_is_the_off_modes_run(off_mode: str, tmp_path: Path) -> None:
    """Off all the run: with ``off_mode = "base"`` the base run, else the strategy's, vehicle by vehicle."""
    sc = load_scenario("1A", overrides=[("adaptive.off_mode", off_mode)]).with_duration(600.0)
    adaptive = simulate(sc, CONTROLLERS["comc"](sc, 4), 4, tmp_path / "adaptive")
    alone = simulate(sc, CONTROLLERS[off_mode](sc, 4), 4, tmp_path / "alone")
    assert adaptive["comc_active"] is False and adaptive["adaptive_switches"] == 0
    assert adaptive["off_mode"] == off_mode
    a = pd.read_parquet(tmp_path / "adaptive" / "vehicles.parquet")
    b = pd.read_parquet(tmp_path / "alone" / "vehicles.parquet")
    pd.testing.assert_frame_equal(a, b)
    assert adaptive["overall_delay_s"] == alone["overall_delay_s"]


def test_into_the_peak_it_plans_for_the_peak_demand(tmp_path: Path) -> None:
    """The peak's seed 3 to 30 minutes into the peak demand (2C).

    Before the switch-on restart CoMC came on with the shoulder's plan (n = 4 for 298 veh/h) and
    32 vehicles were gated (hidden from CoMC) over the 3 h run before; the gate is gone, and the
    queue holds every ramp vehicle (docs/adaptive.md).
    """
    sc = load_scenario("peak", overrides=UNCONTROLLED).with_duration(5400.0)
    summary = simulate(sc, CONTROLLERS["comc"](sc, 3), 3, tmp_path)
    trace = pd.read_parquet(tmp_path / "plan_trace.parquet")
    on = trace[trace["mode"] == "active"].iloc[0]
    assert 3600.0 < on["t_s"] < 4200.0
    assert on["plan_ramp_vph"] == pytest.approx(on["ramp_est_vph"]) and on["plan_ramp_vph"] > 400.0
    assert "adaptive_gated" not in summary
    assert summary["queue_overflow"] == 0  # the queue passed the room once (33 of 32), never the ramp
    assert summary["collisions"] == 0 and summary["teleports"] == 0


def test_by_default_virtual_platoon_merges_while_off_and_the_rule_compares_with_it() -> None:
    """Virtual-platoon has less delay than CoMC in every Table IV scenario (results/strategies)."""
    sc = load_scenario("2C")
    assert sc.adaptive.off_mode == "virtual-platoon" and sc.adaptive.compare_with == "off-mode"
    ctl = CONTROLLERS["comc"](sc, 1)
    assert ctl.benefit.at(1800.0, 500.0) < 0  # type: ignore[attr-defined]
    base = CONTROLLERS["comc"](load_scenario("2C", overrides=[("adaptive.compare_with", "base")]), 1)
    assert base.benefit.at(1800.0, 500.0) > 100.0  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match=r"'virtual-platoon': .*cav_share = 0.5.*off_mode = 'base'"):
        CONTROLLERS["comc"](sc.with_cav_share(0.5), 1)


def test_on_two_lanes_it_reads_a_loop_a_lane_and_runs_the_merge_lane_plan(tmp_path: Path) -> None:
    """2L-2C, 900 s, with a benefit table that says CoMC pays everywhere (the rule is not under test)."""
    sc = load_scenario("2L-2C").with_duration(900.0)
    pays = BenefitMap((1000.0, 6000.0), (100.0, 900.0), ((50.0, 50.0), (50.0, 50.0)))
    ctrl = AdaptiveCoMCController(
        sc.planner_params(), 2, sc.comc, sc.adaptive, "tabulated", sc.run.border_m, None, pays,
        main_lanes=2, upstream_m=sc.network.upstream_m,
    )  # fmt: skip
    summary = simulate(sc, ctrl, 2, tmp_path)
    xml = (tmp_path / "detectors.add.xml").read_text()
    for lane in (0, 1):  # where the lane discipline begins, 100 m after the entry
        assert f'<inductionLoop id="adaptive_main_L{lane}" lane="main_up_{lane}" pos="100.000"' in xml
    trace = pd.read_parquet(tmp_path / "plan_trace.parquet")
    row = trace[trace["t_s"] == 600.5].iloc[0]
    assert row["main_est_vph"] == pytest.approx(3600.0, rel=0.15)  # both lanes' total
    assert summary["comc_active"] and summary["cycles"] > 0 and summary["comc_main_lanes"] == 2
    assert summary["courtesy_planned_vph"] > 0 and summary["courtesy_moved"] > 0
    assert summary["collisions"] == 0 and summary["teleports"] == 0 and summary["emergency_brakes"] == 0


def test_switched_on_over_a_broken_down_merge_it_waits_for_the_vehicles_it_inherits(tmp_path: Path) -> None:
    """3L-2C seed 10 to 300 s: CoMC switches on at 180.5 s beside ramp vehicles the base's merge left.

    Without the wait, one of them, standing 212 m down the acceleration lane, changed into the merge
    lane ahead of the first platoon's member, which ran into it at 264.4 s.
    """
    sc = load_scenario("3L-2C").with_duration(300.0)
    summary = simulate(sc, CONTROLLERS["comc"](sc, 10), 10, tmp_path)
    assert summary["comc_active"] and summary["adaptive_inherited"] > 0
    assert summary["adaptive_inherited_waits"] > 0
    assert summary["collisions"] == 0 and summary["teleports"] == 0


def test_a_warm_start_keeps_the_three_lane_merge_from_breaking_down_before_the_first_decision(
    tmp_path: Path,
) -> None:
    """3L-2C seed 8 to 400 s: started on with the scenario's demand, nothing is inherited.

    Started off, CoMC came on at 240.5 s beside about 20 ramp vehicles the base's merge had left on
    the acceleration lane, and main.259 braked at 9 m/s2 for one of them at 263.7 s.
    """
    sc = load_scenario("3L-2C", overrides=[("adaptive.warm_start", True)]).with_duration(400.0)
    summary = simulate(sc, CONTROLLERS["comc"](sc, 8), 8, tmp_path)
    assert summary["comc_active"] and summary["adaptive_switches"] == 1 and summary["cycles"] > 0
    assert summary["adaptive_inherited"] == 0 and summary["adaptive_active_s"] == pytest.approx(360.5)
    assert summary["collisions"] == 0 and summary["teleports"] == 0 and summary["emergency_brakes"] == 0


def test_a_warm_start_plans_for_the_scenarios_demand_over_its_first_plan_window() -> None:
    cold = CONTROLLERS["comc"](load_scenario("3L-2C"), 1)
    assert cold._prior is None  # type: ignore[attr-defined]
    shares = ("demand.main_lane_shares", [0.4, 0.3, 0.3])
    sc = load_scenario("3L-2C", overrides=[("adaptive.warm_start", True), shares])
    prior = CONTROLLERS["comc"](sc, 1)._prior  # type: ignore[attr-defined]
    assert (prior.main_vph, prior.ramp_vph) == (5400.0, 500.0) and prior.lane_shares == (0.4, 0.3, 0.3)
    peak = load_scenario("peak", overrides=[("adaptive.warm_start", True)])
    prior = CONTROLLERS["comc"](peak, 1)._prior  # type: ignore[attr-defined]
    assert prior.main_vph < peak.demand.main_vph  # the profile's mean over [0, 300 s), its shoulder


def test_on_four_lanes_it_says_no_benefit_table_was_measured() -> None:
    four = load_scenario("3L-2C", overrides=[("network.main_lanes", 4), ("demand.main_vph", 7200.0)])
    with pytest.raises(ConfigError, match=r"benefit-4L\.csv: no benefit table measured on 4 .* \(1, 2, 3\)"):
        CONTROLLERS["comc"](four, 1)
    assert CONTROLLERS["comc"](load_scenario("3L-2C"), 1).benefit.at(5400.0, 500.0) > 0  # type: ignore[attr-defined]
