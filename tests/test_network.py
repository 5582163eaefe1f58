"""The corridor network: lengths, speeds and connections as built by netconvert."""

from __future__ import annotations

from pathlib import Path

import pytest
import sumolib

from comc_sim.corridor.network import (
    ACC,
    MAIN_DOWN,
    MAIN_UP,
    RAMP,
    CorridorGeometry,
    build_network,
    committed_geometry,
    default_network_dir,
    network_for,
)


def _net(path: Path) -> sumolib.net.Net:
    return sumolib.net.readNet(str(path))


def test_committed_net_has_paper_lengths_to_1_m() -> None:
    net = _net(default_network_dir() / "corridor.net.xml")
    expected = {MAIN_UP: 2000.0, RAMP: 700.0, ACC: 240.0, MAIN_DOWN: 500.0}
    for edge_id, length_m in expected.items():
        edge = net.getEdge(edge_id)
        for lane in edge.getLanes():
            assert lane.getLength() == pytest.approx(length_m, abs=1.0)
    assert committed_geometry() == CorridorGeometry()


def test_design_speeds_and_lane_counts() -> None:
    net = _net(default_network_dir() / "corridor.net.xml")
    assert net.getEdge(MAIN_UP).getSpeed() == pytest.approx(120 / 3.6, abs=1e-3)
    assert net.getEdge(RAMP).getSpeed() == pytest.approx(60 / 3.6, abs=1e-3)
    assert net.getEdge(ACC).getLaneNumber() == 2
    assert net.getEdge(MAIN_UP).getLaneNumber() == 1
    assert net.getEdge(MAIN_DOWN).getLaneNumber() == 1


def test_connections_are_not_crossed() -> None:
    net = _net(default_network_dir() / "corridor.net.xml")
    pairs = {
        (c.getFromLane().getID(), c.getToLane().getID())
        for edge in net.getEdges()
        for conns in edge.getOutgoing().values()
        for c in conns
    }
    assert pairs == {("main_up_0", "acc_1"), ("ramp_0", "acc_0"), ("acc_1", "main_down_0")}


def test_changed_geometry_gives_a_new_net(tmp_path: Path) -> None:
    geometry = CorridorGeometry(acc_lane_m=300.0, ramp_m=650.0)
    net_path = network_for(geometry, tmp_path)
    assert net_path.parent == tmp_path
    net = _net(net_path)
    assert net.getEdge(ACC).getLength() == pytest.approx(300.0, abs=1.0)
    assert net.getEdge(RAMP).getLength() == pytest.approx(650.0, abs=1.0)


def test_rebuild_reproduces_the_committed_net(tmp_path: Path) -> None:
    build_network(CorridorGeometry(), tmp_path)
    for suffix in ("net.xml", "nod.xml", "edg.xml", "con.xml", "geometry.json"):
        rebuilt = (tmp_path / f"corridor.{suffix}").read_bytes()
        assert rebuilt == (default_network_dir() / f"corridor.{suffix}").read_bytes(), suffix


def test_ideal_times_match_the_paper() -> None:
    g = CorridorGeometry()
    # Table V - VI: mainline 77.22 - 1.02 = 76.20 s, ramp 70.93 - 15.73 = 55.20 s
    assert g.ideal_time_s("main", 100.0, g.trip_length_m("main") - 100.0) == pytest.approx(76.20, abs=0.01)
    assert g.ideal_time_s("ramp", 100.0, g.trip_length_m("ramp") - 100.0) == pytest.approx(55.20, abs=0.01)
    assert g.x_m(RAMP, 0.0) == -700.0
    assert g.x_m(MAIN_DOWN, 10.0) == 250.0
