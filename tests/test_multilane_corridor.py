"""The corridor on more than one mainline lane: network, demand, detectors, lane measurements."""

from __future__ import annotations

import json
from pathlib import Path

import libsumo
import numpy as np
import pandas as pd
import pytest
import sumolib

from comc_sim.config import ConfigError
from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.base import NO_NEEDS, BaseController, Facade
from comc_sim.corridor.demand import arrivals, vtype_xml
from comc_sim.corridor.network import (
    ACC,
    MAIN_DOWN,
    MAIN_ROUTE,
    MAIN_UP,
    RAMP,
    CorridorGeometry,
    build_network,
    lane_detector_id,
    split_lane_detector,
)
from comc_sim.corridor.scenario import builtin_scenario_names, load_scenario
from comc_sim.plots.runs import plot_lane_contours
from comc_sim.sim.lanes import lane_change_sections, moved_left_before_merge
from comc_sim.sim.records import pool_lanes, read_lane_changes
from comc_sim.sim.run_folder import detectors_xml
from comc_sim.sim.runner import simulate
from script_loader import load_script


@pytest.mark.parametrize("lanes", [2, 3, 4])
def test_network_joins_the_acceleration_lane_to_the_rightmost_lane(tmp_path: Path, lanes: int) -> None:
    net = sumolib.net.readNet(str(build_network(CorridorGeometry(main_lanes=lanes), tmp_path)))
    assert len(net.getEdge(MAIN_UP).getLanes()) == lanes
    assert len(net.getEdge(ACC).getLanes()) == lanes + 1
    assert len(net.getEdge(MAIN_DOWN).getLanes()) == lanes
    out = {
        lane.getID(): [c.getToLane().getID() for c in lane.getOutgoing()]
        for edge in net.getEdges()
        for lane in edge.getLanes()
    }
    assert out[f"{RAMP}_0"] == [f"{ACC}_0"]
    assert out[f"{ACC}_0"] == []  # the acceleration lane is a dead end
    for k in range(lanes):
        assert out[f"{MAIN_UP}_{k}"] == [f"{ACC}_{k + 1}"]
        assert out[f"{ACC}_{k + 1}"] == [f"{MAIN_DOWN}_{k}"]
    for lane in net.getEdge(ACC).getLanes():
        assert lane.getLength() == pytest.approx(240.0, abs=1.0)
    text = (tmp_path / "corridor.net.xml").read_text()
    assert text.count('changeRight="authority"') == 1
    assert '<lane id="acc_1" index="1"' in text.split('changeRight="authority"')[0].rsplit("\n", 1)[-1]


def test_one_lane_net_has_no_lane_rule(tmp_path: Path) -> None:
    build_network(CorridorGeometry(), tmp_path)
    assert "changeRight" not in (tmp_path / "corridor.net.xml").read_text()


def test_main_lanes_out_of_range_names_the_key() -> None:
    with pytest.raises(ConfigError, match=r"main_lanes.*allowed \[1, 4\]"):
        load_scenario("2L-2C", overrides=[("network.main_lanes", 5)])


def test_mainline_demand_is_bounded_per_lane() -> None:
    too_many = r"main_vph: 6000 is out of range for \[network\] main_lanes = 1; allowed \[0, 5000\]"
    with pytest.raises(ConfigError, match=too_many):
        load_scenario("2C", overrides=[("demand.main_vph", 6000.0)])
    assert load_scenario("2L-2C", overrides=[("demand.main_vph", 6000.0)]).demand.main_vph == 6000.0


def test_depart_speed_is_checked() -> None:
    with pytest.raises(ConfigError, match="depart_speed = 'bogus'; allowed desired"):
        load_scenario("2C", overrides=[("demand.depart_speed", "bogus")])


def test_shares_close_to_one_are_drawn_as_given() -> None:
    thirds = load_scenario("3L-2C", overrides=[("demand.main_lane_shares", [0.3333333] * 3)])
    lanes = np.array([a.lane for a in arrivals(thirds, seed=1) if a.stream == "main"])
    assert set(lanes) == {0, 1, 2}


def test_lane_shares_must_match_the_lanes_and_add_up() -> None:
    with pytest.raises(ConfigError, match="one share per lane"):
        load_scenario("2L-2C", overrides=[("demand.main_lane_shares", [0.2, 0.3, 0.5])])
    with pytest.raises(ConfigError, match=r"add up to 0\.9"):
        load_scenario("2L-2C", overrides=[("demand.main_lane_shares", [0.4, 0.5])])


def test_lanes_are_drawn_with_their_shares_and_leave_the_arrival_times_alone() -> None:
    two = load_scenario("2L-2C", overrides=[("demand.main_lane_shares", [0.3, 0.7])])
    one = load_scenario("2C", overrides=[("demand.main_vph", 3600.0)])
    a2, a1 = arrivals(two, seed=7), arrivals(one, seed=7)
    assert [(a.veh_id, a.depart_s) for a in a2] == [(a.veh_id, a.depart_s) for a in a1]
    assert all(a.lane == 0 for a in a1)
    main = np.array([a.lane for a in a2 if a.stream == "main"])
    assert set(main) == {0, 1}
    assert (main == 0).mean() == pytest.approx(0.3, abs=0.02)  # 7200 vehicles: SD of the share 0.005
    assert all(a.lane == 0 for a in a2 if a.stream == "ramp")


def test_builtin_scenarios_include_the_multilane_ones_but_not_their_shared_file() -> None:
    names = builtin_scenario_names()
    assert {"2L-1A", "2L-2C", "2L-2D", "3L-2C"} <= set(names)
    assert "multilane" not in names and "defaults" not in names
    assert load_scenario("3L-2C").network.main_lanes == 3
    s = load_scenario("2L-1A")
    assert (s.lane_change.lc_speed_gain, s.lane_change.lc_keep_right) == (1.0, 1.0)
    assert load_scenario("1A").lane_change.lc_keep_right == 0.0


def test_detectors_are_one_per_lane_on_more_lanes_and_keep_their_names_on_one() -> None:
    two = load_scenario("2L-2C")
    text = detectors_xml(two, two.network)
    assert 'id="entry_main_L0" lane="main_up_0"' in text and 'id="entry_main_L1" lane="main_up_1"' in text
    assert 'id="exit_L1" lane="main_down_1"' in text
    assert 'id="xs_2100_L1" lane="acc_2"' in text  # 100 m past MP, on the acceleration-lane edge
    one = load_scenario("2C")
    text1 = detectors_xml(one, one.network)
    assert 'id="entry_main" lane="main_up_0"' in text1 and "_L0" not in text1
    assert split_lane_detector(lane_detector_id("xs_500", 1, 2)) == ("xs_500", 1)
    assert split_lane_detector("xs_500") == ("xs_500", 0)


def test_pooled_lanes_add_flows_and_weigh_speeds_by_vehicles() -> None:
    lanes = pd.DataFrame({
        "begin_s": [0.0, 0.0, 0.0, 0.0], "end_s": [300.0] * 4, "dist_m": [500.0, 500.0, 600.0, 600.0],
        "lane": [0, 1, 0, 1], "vehicles": [10, 30, 0, 5], "flow_vph": [120.0, 360.0, 0.0, 60.0],
        "speed_mps": [10.0, 30.0, np.nan, 20.0], "harmonic_speed_mps": [8.0, 24.0, np.nan, 16.0],
        "occupancy_pct": [1.0, 2.0, 0.0, 1.0],
    })  # fmt: skip
    pooled = pool_lanes(lanes)
    assert list(pooled["vehicles"]) == [40, 5]
    assert list(pooled["flow_vph"]) == [480.0, 60.0]
    assert pooled["speed_mps"].iloc[0] == pytest.approx(25.0)
    assert pooled["harmonic_speed_mps"].iloc[0] == pytest.approx(40 / (10 / 8 + 30 / 24))
    assert pooled["speed_mps"].iloc[1] == pytest.approx(20.0)
    one = pool_lanes(lanes[lanes["lane"] == 0])
    assert list(one.columns) == [
        "begin_s", "end_s", "dist_m", "vehicles", "flow_vph", "speed_mps", "harmonic_speed_mps",
    ]  # fmt: skip


def test_lane_change_sections_and_moves_left() -> None:
    changes = pd.DataFrame({
        "time_s": [1.0, 2.0, 3.0, 4.0], "veh": ["main.1", "main.1", "main.2", "ramp.0"],
        "stream": ["main", "main", "main", "ramp"], "edge": [MAIN_UP, MAIN_UP, ACC, ACC],
        "from_lane": [0, 0, 1, -1], "to_lane": [1, 1, 0, 0], "x_m": [-150.0, -50.0, 20.0, 30.0],
        "speed_mps": [30.0] * 4, "reason": ["cooperative"] * 4,
    })  # fmt: skip
    assert list(moved_left_before_merge(changes)) == ["main.1"]
    sections = lane_change_sections(changes)
    assert sections.to_dict("records") == [
        {"from_m": -200.0, "stream": "main", "direction": "left", "changes": 1},
        {"from_m": -100.0, "stream": "main", "direction": "left", "changes": 1},
        {"from_m": 0.0, "stream": "main", "direction": "right", "changes": 1},
        {"from_m": 0.0, "stream": "ramp", "direction": "left", "changes": 1},
    ]


def test_lane_changes_are_read_as_mainline_lanes_and_positions(tmp_path: Path) -> None:
    path = tmp_path / "changes.xml"
    path.write_text(
        "<lanechanges>\n"
        '  <change id="main.3" type="main" time="12.0" from="main_up_0" to="main_up_1" dir="1" speed="30.0" '
        'pos="1900.0" reason="cooperative"/>\n'
        '  <change id="ramp.1" type="ramp" time="20.0" from="acc_0" to="acc_1" dir="1" speed="20.0" '
        'pos="55.5" reason="strategic|urgent"/>\n'
        '  <change id="main.4" type="main" time="30.0" from="main_down_1" to="main_down_0" dir="-1" '
        'speed="33.0" pos="10.0" reason="keepRight"/>\n'
        "</lanechanges>\n"
    )
    changes = read_lane_changes(path, CorridorGeometry(main_lanes=2))
    assert changes[["veh", "stream", "from_lane", "to_lane", "x_m"]].to_dict("records") == [
        {"veh": "main.3", "stream": "main", "from_lane": 0, "to_lane": 1, "x_m": -100.0},
        {"veh": "ramp.1", "stream": "ramp", "from_lane": -1, "to_lane": 0, "x_m": 55.5},
        {"veh": "main.4", "stream": "main", "from_lane": 1, "to_lane": 0, "x_m": 250.0},
    ]
    assert list(changes["reason"]) == ["cooperative", "strategic|urgent", "keepRight"]
    assert read_lane_changes(tmp_path / "absent.xml", CorridorGeometry()).empty


@pytest.mark.integration
def test_two_lane_base_run_measures_each_lane(tmp_path: Path) -> None:
    scenario = load_scenario("2L-2C").with_duration(400.0)
    simulate(scenario, CONTROLLERS["base"](scenario, 3), seed=3, out_dir=tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["main_lanes"] == 2
    assert summary["collisions"] == 0 and summary["teleports"] == 0
    lanes = pd.read_parquet(tmp_path / "lane_cross_sections.parquet")
    assert set(lanes["lane"]) == {0, 1}
    pooled = pd.read_parquet(tmp_path / "cross_sections.parquet").set_index(["begin_s", "dist_m"])
    per_lane = lanes.groupby(["begin_s", "dist_m"])
    assert (pooled["vehicles"] == per_lane["vehicles"].sum()).all()
    assert (pooled["speed_mps"] <= per_lane["speed_mps"].max() + 1e-9).all()
    assert (pooled["speed_mps"] >= per_lane["speed_mps"].min() - 1e-9).all()
    changes = pd.read_parquet(tmp_path / "lane_changes.parquet")
    assert not (changes["to_lane"] == -1).any()  # nobody changes into the acceleration lane
    ramp = changes[changes["stream"] == "ramp"]
    assert ((ramp["from_lane"] == -1) & (ramp["to_lane"] == 0)).sum() > 0
    assert summary["lane_changes"] == len(changes)
    entry = summary["lane0_flow_entry_vph"] + summary["lane1_flow_entry_vph"]
    assert entry == pytest.approx(3600.0, rel=0.15)  # the demand, from the first possible arrival on
    assert summary["merge_lane_share_entry"] == pytest.approx(0.5, abs=0.1)  # equal shares drawn
    vehicles = pd.read_parquet(tmp_path / "vehicles.parquet")
    assert vehicles["completed"].sum() == summary["vehicles_completed"] > 100
    text = load_script("lane_report").report(tmp_path)
    flows = (summary["lane0_flow_entry_vph"], summary["lane1_flow_entry_vph"])
    assert f"| entry | {flows[0]:.0f} | {flows[1]:.0f} |" in text
    ramp_out = changes[(changes["stream"] == "ramp") & (changes["from_lane"] == -1)]
    for reason, count in ramp_out.groupby("reason").size().items():
        assert f"| ramp | -1 | 0 | from MP on | {reason.replace('|', ' + ')} | {count} |" in text
    plot_lane_contours(lanes, scenario.network.upstream_m, tmp_path / "lanes.png", "2L-2C base")
    assert (tmp_path / "lanes.png").stat().st_size > 10_000


def test_the_mainline_keeps_its_own_merger_side_keys_on_more_lanes() -> None:
    """multilane.toml gives the mainline SUMO's merger-side keys; the ramp keeps the profile's."""
    two = load_scenario("2L-2C")
    main, ramp = vtype_xml(two, "main"), vtype_xml(two, "ramp")
    assert 'lcAssertive="1.0"' in main and 'lcStrategic="1.0"' in main and 'lcLookaheadLeft="2.0"' in main
    assert f'lcAssertive="{two.lane_change.lc_assertive}"' in ramp and two.lane_change.lc_assertive != 1.0
    one = load_scenario("2C")
    assert vtype_xml(one, "main") == vtype_xml(one, "ramp").replace('id="ramp"', 'id="main"')


class _LaneProbe(BaseController):
    """Compares the facade's lane reads with every vehicle's position read from libsumo, each second."""

    decision_period_s = 1.0
    needs = NO_NEEDS

    def __init__(self) -> None:
        self.compared = 0
        self.found = 0

    def step(self, sim: Facade) -> None:
        geo = sim.geometry()
        for lane in range(geo.main_lanes):
            everyone = []
            for edge in MAIN_ROUTE:
                index = geo.acc_lane_index(lane) if edge == ACC else lane
                for veh in libsumo.lane.getLastStepVehicleIDs(f"{edge}_{index}"):
                    everyone.append((geo.edge_start_x_m(edge) + libsumo.vehicle.getLanePosition(veh), veh))
            for low, high in ((-2000.0, 740.0), (-1900.0, 240.0), (-1234.5, -634.5), (-10.0, 30.0)):
                brute = [veh for x, veh in sorted(everyone, reverse=True) if low <= x <= high]
                assert sim.lane_vehicles(lane, low, high) == brute
                self.compared += 1
                self.found += len(brute)


def test_lane_reads_agree_with_every_position_on_a_real_three_lane_run(tmp_path: Path) -> None:
    scenario = load_scenario("3L-2C").with_duration(300.0)
    probe = _LaneProbe()
    simulate(scenario, probe, seed=2, out_dir=tmp_path)
    assert probe.compared == 300 * 3 * 4
    assert probe.found > 10_000
