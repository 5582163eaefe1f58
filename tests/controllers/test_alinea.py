"""ALINEA: the regulator by hand, the controller against the fake facade, the meter on the real SUMO."""

from __future__ import annotations

import dataclasses
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.alinea import (
    LINE_GAP_M,
    LOOP_ID,
    AlineaController,
    alinea_rate,
    clears_in_s,
    discharge_count,
    green_s,
    metering_rate,
    occupied_places,
    queue_rate_vph,
    storage_veh,
)
from comc_sim.controllers.base import Signal
from comc_sim.corridor.controller_specs import AlineaSpec
from comc_sim.corridor.network import METER_NODE, RAMP_END, CorridorGeometry
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.runner import simulate
from fake_facade import FakeFacade, FakeVehicle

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


@pytest.mark.parametrize(
    ("queued", "demand", "expected"),
    [
        (51, 500.0, 500.0),  # at the storage: let the demand through
        (60, 500.0, 1040.0),  # 9 over: 9 more in the next 60 s (540 veh/h) on top of the demand
        (40, 500.0, -160.0),  # 11 under: room to store 11 more than arrive
    ],
)
def test_the_queue_rate(queued: int, demand: float, expected: float) -> None:
    assert queue_rate_vph(queued, 51, demand, 60.0) == pytest.approx(expected)


def test_the_meter_runs_at_the_larger_rate_within_its_bounds() -> None:
    assert metering_rate(240.0, 1040.0, SPEC) == pytest.approx(1040.0)  # the queue's rate rules
    assert metering_rate(860.0, -160.0, SPEC) == pytest.approx(860.0)  # ALINEA's rules
    assert metering_rate(240.0, 3440.0, SPEC) == pytest.approx(SPEC.max_rate_vph)
    assert metering_rate(100.0, -50.0, SPEC) == pytest.approx(SPEC.min_rate_vph)


def test_the_storage_ends_the_reserve_before_the_ramp_entry() -> None:
    spacing = 4.37 + 1.5 + 2.0
    # 700 m ramp, stop line 150 m before MP, 150 m reserve: places 0..50, the last one's rear 548.9 m
    # from MP (1.1 m inside the storage); place 51's would be 556.7 m, in the reserve
    assert storage_veh(SPEC, 700.0, spacing) == 51
    assert LINE_GAP_M + 50 * spacing + 4.37 <= 700.0 - 150.0 - 150.0 < LINE_GAP_M + 51 * spacing + 4.37
    short = dataclasses.replace(SPEC, queue_reserve_m=540.0)  # 10 m left: one place
    assert storage_veh(short, 700.0, spacing) == 1


def test_a_full_ramp_raises_the_rate_to_the_queue_rate_not_a_flush() -> None:
    """Over its storage, the meter lets go w - w_max + the last cycle's arrivals, no more.

    Then ALINEA takes over again from its own rate, not from the one r_Q made the meter run.
    """
    sim, ctl = FakeFacade(), AlineaController(SPEC)
    ctl.start(sim)
    sim.occupancy_pct[LOOP_ID] = 40.0  # ALINEA at its smallest rate from the second cycle on
    sim.advance(ctl, 61.0)  # t = 61 s: a cycle of 240 veh/h (green 8 s: 4 vehicles) began at 60 s
    assert ctl.cycles[-1].rate_vph == pytest.approx(240.0) and not ctl.cycles[-1].override
    for k in range(55):  # 55 vehicles arrive 5 m short of their places (the fake drives them there)
        sim.add(f"ramp.{k}", "ramp", ctl.queue.place_x_m(k) - 5.0, speed_mps=0.0)
    sim.advance(ctl, 58.9)
    assert ctl.released == 4
    sim.advance(ctl, 0.1)  # t = 120 s: 51 queued, 55 arrived in the last 60 s
    full = ctl.cycles[-1]
    assert full.queue_veh == 51 == ctl.storage_veh  # 4 let go, the rest moved up onto places 0-50
    assert full.demand_vph == pytest.approx(55 * 60.0)
    assert full.override and full.rate_vph == pytest.approx(metering_rate(240.0, 3300.0, SPEC))
    sim.occupancy_pct[LOOP_ID] = 5.0  # 5 % under o*
    sim.advance(ctl, 59.9)
    assert ctl.released == 4 + 30  # the cycle's 60 s green at 1800 veh/h: 30 of the 51
    sim.advance(ctl, 0.1)  # t = 180 s
    after = ctl.cycles[-1]
    assert after.queue_veh == 21 and after.demand_vph == 0.0 and not after.override
    assert after.rate_vph == pytest.approx(240.0 + 70.0 * 5.0)  # from ALINEA's 240, not the 1800 run


def test_a_spread_queue_counts_the_places_up_to_its_tail() -> None:
    """A queue still moving up after a green holds the ramp back to its standing tail, not its count."""
    spacing = 4.37 + 1.5 + 2.0
    place0 = -SPEC.stop_line_m - LINE_GAP_M
    assert occupied_places(math.inf, place0, spacing) == 0
    assert occupied_places(place0, place0, spacing) == 1
    assert occupied_places(place0 - 60 * spacing - 3.0, place0, spacing) == 61  # 3 m off place 60
    sim, ctl = FakeFacade(), AlineaController(SPEC)
    for i, x in enumerate([place0, place0 - spacing, -630.0]):  # two at the line, one standing at 630 m
        sim.fleet[f"ramp.{i}"] = FakeVehicle("ramp", x, 0.0, hold_x_m=x)
    assert ctl._queued_veh(sim) == occupied_places(-630.0, place0, spacing) == 62


def test_steady_arrivals_keep_the_queue_at_its_storage() -> None:
    """500 veh/h into a meter held at 240 veh/h: the queue grows to w_max, then no further.

    The meter lets the demand through and w stays within one cycle's arrivals of w_max.
    """
    sim, ctl = FakeFacade(), AlineaController(SPEC)
    ctl.start(sim)
    sim.occupancy_pct[LOOP_ID] = 40.0
    for k in range(250):  # one every 7.2 s at the ramp entry for 1800 s
        sim.advance(ctl, 7.2)
        sim.add(f"ramp.{k}", "ramp", -sim.geometry().ramp_m + 1.0)
    cycles = pd.DataFrame([vars(c) for c in ctl.cycles])
    assert not cycles["override"].iloc[:10].any()  # 60 s at 1800 veh/h, then 240 veh/h while it fills
    active = cycles[cycles["override"]]
    assert len(active) >= 10
    assert active["rate_vph"].mean() == pytest.approx(500.0, abs=60.0)
    assert cycles["queue_veh"].max() <= ctl.storage_veh + 10  # 500 veh/h: 8.3 arrivals a cycle
    assert ctl.summary()["most_queued_veh"] <= ctl.storage_veh + 10


def test_the_metered_corridor_splits_the_ramp_at_the_stop_line() -> None:
    geo = CorridorGeometry(ramp_meter_m=150.0)
    assert geo.route("ramp")[:2] == ("ramp", RAMP_END)
    assert geo.edge_lengths_m()["ramp"] + geo.edge_lengths_m()[RAMP_END] == pytest.approx(geo.ramp_m)
    assert geo.ramp_place(-100.0) == (RAMP_END, 50.0) and geo.ramp_place(-300.0) == ("ramp", 400.0)
    assert geo.trip_length_m("ramp") == pytest.approx(CorridorGeometry().trip_length_m("ramp"))


@pytest.mark.integration
def test_alinea_on_the_real_sumo(tmp_path: Path) -> None:
    """2C, 900 s: the meter holds ramp vehicles at its stop line, the loop's occupancy is the regulator's.

    The storage is cut to 19 places (a 400 m reserve), so the queue management works within 900 s.
    """
    scenario = load_scenario("2C").with_duration(900.0)
    alinea = dataclasses.replace(scenario.alinea, queue_reserve_m=400.0)
    scenario = dataclasses.replace(scenario, alinea=alinea)
    summary = simulate(scenario, CONTROLLERS["alinea"](scenario, 1), 1, tmp_path)
    # the meter's own safety: no collision on the ramp (the mainline's stop-and-go in 2C may still
    # bring W99's creeping contacts there, as in the base case: counted in summary.json)
    collisions = pd.read_csv(tmp_path / "collisions.csv")
    assert not collisions["lane"].str.startswith("ramp").any(), collisions
    assert summary["teleports"] == 0 and summary["holds_refused"] == 0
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
    # 0.01 %). An interval that ends with a vehicle on the loop (nVehEntered != nVehContrib) is not
    # compared: the file counts that vehicle's time on the loop in it, libsumo's last-interval value
    # does not (32.02 against 21.17 % for a vehicle standing on the loop in a jam)
    loops = ET.parse(tmp_path / "sumo_control_loops.xml").getroot()
    occupancy = {
        float(i.get("end", "nan")): float(i.get("occupancy", "nan"))
        for i in loops.iter("interval")
        if i.get("nVehEntered") == i.get("nVehContrib")
    }
    compared = [c for _, c in meter.iloc[1:].iterrows() if c["start_s"] in occupancy]
    assert len(compared) >= 8  # of the 15 finished cycles
    for cycle in compared:
        assert cycle["occupancy_pct"] == pytest.approx(occupancy[cycle["start_s"]], abs=0.2)
    # red holds ramp vehicles standing just before the stop line
    traj = pd.read_parquet(tmp_path / "trajectories.parquet")
    on_ramp = (traj["stream"] == "ramp") & (traj["x_m"] < 0)
    standing = traj[on_ramp & (traj["speed_mps"] < 0.1)]
    assert len(standing) > 0
    assert -SPEC.stop_line_m - 2.0 < standing["x_m"].max() <= -SPEC.stop_line_m  # SUMO halts ~1 m short
    assert not math.isnan(float(summary["mean_occupancy_pct"]))
    # every queued vehicle stands at a stop of its own: never closer than CC0 + 2 m minus 0.5 m to the
    # one ahead (left to W99 behind the red light they crept to 0.15 m, 3105 of 3507 standstills)
    queued = traj[on_ramp & (traj["x_m"] < -SPEC.stop_line_m)].sort_values(["time_s", "x_m"])
    gap = queued.groupby("time_s")["x_m"].shift(-1) - queued["x_m"] - 4.37
    assert gap[queued["speed_mps"] < 0.05].min() > 1.5 + 2.0 - 0.5
    # no cycle lets more go than its rate discharges
    assert summary["meter_released"] <= sum(discharge_count(g, SPEC) for g in meter["green_s"])
    # the queue management: it set the rate in some cycles (ALINEA alone sits at 240 veh/h by then),
    # each at (w - w_max) / T + d, and the queue stayed off the ramp's first 150 m (of the 400 m kept)
    assert summary["queue_storage_veh"] == 19
    managed = meter[meter["override"]]
    assert len(managed) >= 2
    for _, c in managed.iterrows():
        wanted = queue_rate_vph(int(c["queue_veh"]), 19, float(c["demand_vph"]), alinea.cycle_s)
        assert c["rate_vph"] == pytest.approx(min(wanted, alinea.max_rate_vph))
    ramp_m = scenario.network.ramp_m
    assert float(summary["longest_queue_m"]) < ramp_m - 150.0  # type: ignore[arg-type]


def test_the_queue_waits_at_its_places_and_green_lets_the_rate_go() -> None:
    """Arrivals get a stop at their queue place; a green lets go as many as its rate discharges."""
    sim, ctl = FakeFacade(), AlineaController(SPEC)
    sim.occupancy_pct[LOOP_ID] = 20.0  # 10 % above the target: 1800, 1100, 400, 240 veh/h
    ctl.start(sim)
    sim.advance(ctl, 119.8)
    places = [ctl.queue.place_x_m(k) for k in range(8)]
    assert places[0] == pytest.approx(-SPEC.stop_line_m - LINE_GAP_M)
    for k, x in enumerate(places):  # eight vehicles standing on the places, downstream-first
        sim.add(f"ramp.{k}", "ramp", x, speed_mps=0.0)
    sim.advance(ctl, 0.1)
    assert [sim.fleet[f"ramp.{k}"].hold_x_m for k in range(8)] == pytest.approx(places)
    assert ctl.released == 0  # red: nobody goes
    sim.advance(ctl, 0.1)  # t = 120 s: the cycle at 400 veh/h, green 13.3 s, lets 7 go
    assert ctl.cycles[-1].rate_vph == pytest.approx(400.0)
    assert ctl.released == discharge_count(ctl.cycles[-1].green_s, SPEC) == 7
    assert sim.fleet["ramp.7"].hold_x_m is not None and sim.fleet["ramp.6"].hold_x_m is None
    sim.advance(ctl, 59.8)
    assert ctl.released == 7  # the rest of the cycle: the last one waits for the next green
    sim.advance(ctl, 0.2)  # t = 180 s: 240 veh/h, 4 may go; one is left
    assert ctl.released == 8


def test_clearing_the_stop_line() -> None:
    assert clears_in_s(0.0, 0.0, 2.75, 16.67) == 0.0
    assert clears_in_s(11.0, 0.0, 2.75, 16.67) == pytest.approx(math.sqrt(2 * 11.0 / 2.75))
    # from the ramp speed: the distance at that speed
    assert clears_in_s(100.0, 16.67, 2.75, 16.67) == pytest.approx(100.0 / 16.67)
    assert discharge_count(8.0, SPEC) == 4 and discharge_count(2.0, SPEC) == 1


def test_the_queue_tail_is_the_rearmost_standing_vehicle() -> None:
    """A vehicle moving up inside the queue does not cut it short (the override must see the tail)."""
    sim, ctl = FakeFacade(), AlineaController(SPEC)
    for i, (x, v) in enumerate([(-160.0, 0.0), (-300.0, 3.0), (-640.0, 0.0)]):  # the middle one moves up
        sim.fleet[f"ramp.{i}"] = FakeVehicle("ramp", x, v, hold_x_m=x)
    assert ctl._queue_tail_m(sim) == pytest.approx(-640.0)


def test_a_vehicle_teleported_out_of_the_queue_is_dropped_and_counted() -> None:
    """SUMO teleports a vehicle that waited too long: the meter forgets it and the queue moves up."""
    sim, ctl = FakeFacade(), AlineaController(SPEC)
    ctl.start(sim)
    sim.occupancy_pct[LOOP_ID] = 40.0  # ALINEA at its smallest rate from the second cycle on
    sim.advance(ctl, 61.0)  # a cycle of 240 veh/h (green 8 s: 4 vehicles) began at 60 s
    for k in range(8):
        sim.add(f"ramp.{k}", "ramp", ctl.queue.place_x_m(k) - 5.0, speed_mps=0.0)
    sim.advance(ctl, 58.0)
    assert ctl.released == 4 and len(ctl.queue.vehicles) == 4
    gone = ctl.queue.vehicles[0]
    sim.remove(gone)  # the fake raises for an unknown vehicle, as SUMO does
    sim.advance(ctl, 61.0)  # through the next green, which lets the new head go
    assert gone not in ctl.queue.vehicles and ctl.released == 7
    assert ctl.summary()["vehicles_lost"] == 1


def test_on_two_lanes_the_regulator_reads_the_mean_occupancy_of_both_lanes() -> None:
    sim, ctl = FakeFacade(), AlineaController(SPEC, main_lanes=2)
    assert [(loop.loop_id, loop.lane, loop.x_m) for loop in ctl.needs.loops] == [
        (f"{LOOP_ID}_L0", 0, SPEC.detector_x_m), (f"{LOOP_ID}_L1", 1, SPEC.detector_x_m),
    ]  # fmt: skip
    ctl.start(sim)
    sim.occupancy_pct[f"{LOOP_ID}_L0"] = 26.0
    sim.occupancy_pct[f"{LOOP_ID}_L1"] = 14.0  # mean 20 %: 10 % above the target, as on one lane at 20 %
    sim.advance(ctl, 180.0)
    assert [c.rate_vph for c in ctl.cycles] == pytest.approx([1800.0, 1100.0, 400.0, 240.0])


@pytest.mark.integration
def test_alinea_meters_a_two_lane_freeway(tmp_path: Path) -> None:
    scenario = load_scenario("2L-2C").with_duration(600.0)
    summary = simulate(scenario, CONTROLLERS["alinea"](scenario, 2), seed=2, out_dir=tmp_path)
    detectors = (tmp_path / "detectors.add.xml").read_text()
    assert f'id="{LOOP_ID}_L0" lane="acc_1"' in detectors and f'id="{LOOP_ID}_L1" lane="acc_2"' in detectors
    assert summary["meter_cycles"] >= 10  # one every 60 s
    assert summary["collisions"] == 0 and summary["teleports"] == 0
    assert summary["vehicles_completed_ramp"] > 0
