"""ALINEA: the regulator by hand, the controller against the fake facade, the meter on the real SUMO."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.controller_specs import AlineaSpec
from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.alinea import LOOP_ID, AlineaController, alinea_rate, green_s
from comc_sim.controllers.base import Signal
from comc_sim.network import METER_NODE, RAMP_END, CorridorGeometry
from comc_sim.run_scenario import load_scenario
from comc_sim.sim import simulate
from fake_facade import FakeFacade

SPEC = AlineaSpec()  # o* = 10 %, K_R = 70 veh/h/%, 240..1800 veh/h, cycle 60 s, saturation 1800 veh/h


@pytest.mark.parametrize(
    ("previous", "occupancy", "expected"),
    [
        (1000.0, 10.0, 1000.0),  # at the target: no change
        (1000.0, 12.0, 860.0),  # 2 % above: 140 veh/h less
        (1000.0, 5.0, 1350.0),  # 5 % below: 350 veh/h more
        (300.0, 30.0, 240.0),  # bounded below
        (1700.0, 0.0, 1800.0),  # bounded above
    ],
)
def test_the_regulator(previous: float, occupancy: float, expected: float) -> None:
    assert alinea_rate(previous, occupancy, SPEC) == pytest.approx(expected)


def test_green_time_discharges_the_rate() -> None:
    assert green_s(900.0, SPEC) == pytest.approx(30.0)  # half the saturation flow: half the cycle
    assert green_s(30.0, SPEC) == pytest.approx(SPEC.min_green_s)
    assert green_s(1800.0, SPEC) == pytest.approx(60.0)


def test_the_controller_follows_the_measured_occupancy() -> None:
    sim, ctl = FakeFacade(), AlineaController(SPEC)
    ctl.start(sim)
    sim.occupancy_pct[LOOP_ID] = 20.0  # 10 % above the target: 700 veh/h less every cycle
    sim.advance(ctl, 180.0)
    rates = [c.rate_vph for c in ctl.cycles]
    assert rates == pytest.approx([1800.0, 1100.0, 400.0, 240.0])
    # within a cycle of 400 veh/h: green for 60 * 400 / 1800 = 13.3 s, then red
    third = ctl.cycles[2]
    changes = [(t - third.start_s, s) for t, s in sim.signals if third.start_s <= t < third.start_s + 60]
    assert [s for _, s in changes] == [Signal.GREEN, Signal.AMBER, Signal.RED]
    # the fake calls every 0.1 s: amber from the first call after 13.3 s, red 4 s later
    assert [t for t, _ in changes] == pytest.approx([0.0, 13.4, 17.4], abs=1e-6)
    assert ctl.summary()["meter_cycles"] == 4


def test_a_queue_near_the_ramp_entry_flushes_the_ramp() -> None:
    sim, ctl = FakeFacade(), AlineaController(SPEC)
    ctl.start(sim)
    sim.occupancy_pct[LOOP_ID] = 40.0
    geo = sim.geometry()
    for i in range(3):  # standing from the stop line back to 40 m from the ramp entry
        sim.add(f"ramp.{i}", "ramp", -geo.ramp_m + 40.0 + 20.0 * i, speed_mps=0.0)
        sim.fleet[f"ramp.{i}"].hold_x_m = sim.fleet[f"ramp.{i}"].x_m
    sim.advance(ctl, 60.0)
    last = ctl.cycles[-1]
    assert last.override and last.rate_vph == SPEC.max_rate_vph
    assert last.queue_tail_m == pytest.approx(-geo.ramp_m + 40.0)


def test_the_metered_corridor_splits_the_ramp_at_the_stop_line() -> None:
    geo = CorridorGeometry(ramp_meter_m=150.0)
    assert geo.route("ramp")[:2] == ("ramp", RAMP_END)
    assert geo.edge_lengths_m()["ramp"] + geo.edge_lengths_m()[RAMP_END] == pytest.approx(geo.ramp_m)
    assert geo.ramp_place(-100.0) == (RAMP_END, 50.0) and geo.ramp_place(-300.0) == ("ramp", 400.0)
    assert geo.trip_length_m("ramp") == pytest.approx(CorridorGeometry().trip_length_m("ramp"))


@pytest.mark.integration
def test_alinea_on_the_real_sumo(tmp_path: Path) -> None:
    """2C, 900 s: the meter holds ramp vehicles at its stop line, the loop's occupancy is the regulator's."""
    scenario = load_scenario("2C").with_duration(900.0)
    summary = simulate(scenario, CONTROLLERS["alinea"](scenario, 1), 1, tmp_path)
    assert summary["collisions"] == 0 and summary["teleports"] == 0
    # no emergency brake on the ramp: the amber lets a vehicle too close to stop clear the line
    # (W99's own merge braking on the through lane, as in the base case, is counted but not the meter's)
    log = (tmp_path / "sumo.log").read_text()
    assert "red traffic light" not in log and "lane 'ramp" not in log
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["scenario"]["network"]["ramp_meter_m"] == SPEC.stop_line_m
    net = ET.parse(next(tmp_path.glob("**/corridor.net.xml"), tmp_path / "corridor.net.xml"))
    assert any(t.get("id") == METER_NODE for t in net.getroot().iter("tlLogic"))
    meter = pd.read_parquet(tmp_path / "meter.parquet")
    assert len(meter) == 16  # cycles starting at 0, 60, ..., 900 s
    # the regulator read what SUMO's own loop output says for each finished cycle (the file rounds to
    # 0.01 %; in an interval that ends with a vehicle standing on the loop the two differ by up to 0.15)
    loops = ET.parse(tmp_path / "sumo_control_loops.xml").getroot()
    occupancy = {float(i.get("end", "nan")): float(i.get("occupancy", "nan")) for i in loops.iter("interval")}
    for _, cycle in meter.iloc[1:].iterrows():
        assert cycle["occupancy_pct"] == pytest.approx(occupancy[cycle["start_s"]], abs=0.2)
    # red holds ramp vehicles standing just before the stop line
    traj = pd.read_parquet(tmp_path / "trajectories.parquet")
    on_ramp = (traj["stream"] == "ramp") & (traj["x_m"] < 0)
    standing = traj[on_ramp & (traj["speed_mps"] < 0.1)]
    assert len(standing) > 0
    assert -SPEC.stop_line_m - 2.0 < standing["x_m"].max() <= -SPEC.stop_line_m  # SUMO halts ~1 m short
    assert not math.isnan(float(summary["mean_occupancy_pct"]))
