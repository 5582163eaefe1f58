"""The per-vehicle strategies' logic on the fake facade: sequence, schedule, projections, hand-back."""

from __future__ import annotations

import dataclasses
import itertools

import pytest

from comc_sim.config import ConfigError
from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.base import LaneChanges
from comc_sim.controllers.pervehicle import FifoOptimalController, VirtualPlatoonController
from comc_sim.controllers.pervehicle.sequence import HAND_BACK_M
from comc_sim.corridor.controller_specs import FifoOptimalSpec, VirtualPlatoonSpec
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.corridor.scenario import load_scenario
from comc_sim.planner.inputs import default_params
from fake_facade import FakeFacade

PARAMS = default_params()


def fifo() -> FifoOptimalController:
    return FifoOptimalController(FifoOptimalSpec(), PARAMS)


def test_vehicles_join_in_the_order_they_pass_their_control_points() -> None:
    """fifo-optimal: the ramp's point 400 m before MP, the mainline's 800 m (the same free-flow time)."""
    sim, ctl = FakeFacade(), fifo()
    ctl.start(sim)
    sim.add("main.0", "main", -790.0)  # passed -800 m 0.3 s ago at 33.3 m/s
    sim.add("ramp.0", "ramp", -398.0)  # passed -400 m 0.12 s ago at 16.7 m/s
    sim.add("main.1", "main", -805.0)  # not yet
    sim.advance(ctl, 0.1)
    assert [e.veh for e in ctl.order] == ["main.0", "ramp.0"]
    sim.advance(ctl, 0.3)
    assert [e.veh for e in ctl.order] == ["main.0", "ramp.0", "main.1"]
    assert sim.fleet["ramp.0"].lane_changes is LaneChanges.NONE  # its merge waits for its turn


def test_fifo_times_follow_the_predecessor() -> None:
    """t_i >= t_{i-1} + S / v_m from the other road, + delta / v_m on the same road."""
    sim, ctl = FakeFacade(), fifo()
    ctl.start(sim)
    sim.add("main.0", "main", -795.0)
    sim.add("ramp.0", "ramp", -399.0)
    sim.add("ramp.1", "ramp", -390.0, speed_mps=16.67)
    sim.advance(ctl, 0.1)
    slots = {e.veh: e.slot_s for e in ctl.order}
    order = [e.veh for e in ctl.order]
    assert order == ["ramp.1", "main.0", "ramp.0"]
    v_m = 60 / 3.6
    assert ctl.same_road_s == pytest.approx((PARAMS.length + PARAMS.cc0 + PARAMS.cc1 * v_m) / v_m)
    assert ctl.other_road_s == pytest.approx(30.0 / v_m)
    assert slots["main.0"] >= slots["ramp.1"] + ctl.other_road_s - 1e-9
    assert slots["ramp.0"] >= slots["main.0"] + ctl.other_road_s - 1e-9


def test_fifo_drives_to_v_m_at_mp_then_hands_back() -> None:
    """A lone mainline vehicle slows to v_m by MP, keeps it through the merging zone, is let go after."""
    sim, ctl = FakeFacade(), fifo()
    ctl.start(sim)
    sim.add("main.0", "main", -790.0)
    v_m = ctl.v_m
    while sim.fleet["main.0"].x_m < 0:
        sim.advance(ctl, 0.1)
    assert sim.fleet["main.0"].speed_mps == pytest.approx(v_m, abs=0.3)
    entry = ctl.order[0]
    assert abs(sim.now_s - entry.slot_s) < 0.5  # on its time
    while sim.fleet["main.0"].x_m < ctl.spec.merge_zone_m + 1:
        sim.advance(ctl, 0.1)
    assert sim.fleet["main.0"].command_mps is None and entry.done


def test_a_ramp_vehicle_merges_at_mp_or_is_handed_back_late() -> None:
    sim, ctl = FakeFacade(), fifo()
    ctl.start(sim)
    sim.add("ramp.0", "ramp", -399.0)
    sim.add("ramp.1", "ramp", -300.0)
    sim.refuse_changes.add("ramp.1")
    sim.advance(ctl, 60.0)
    merged, late = (next(e for e in ctl.log if e.veh == v) for v in ("ramp.0", "ramp.1"))
    assert ("change_lane" in [what for _, what, veh in sim.log if veh == "ramp.0"])
    assert merged.merged_x_m == pytest.approx(0.0, abs=4.0) and not merged.late_merge
    assert late.late_merge and late.done
    assert late.released_s == pytest.approx(late.reached_mp_s + (240 - HAND_BACK_M) / ctl.v_m, abs=1.0)
    assert sim.fleet.get("ramp.1") is None or sim.fleet["ramp.1"].lane_changes is LaneChanges.DEFAULT
    assert ctl.summary()["sequence_late_merges"] == 1 and ctl.summary()["sequence_merged"] == 1


def test_nobody_joins_while_not_accepting_or_excluded() -> None:
    sim, ctl = FakeFacade(), fifo()
    ctl.start(sim)
    ctl.accepting = False
    sim.add("main.0", "main", -700.0)
    sim.advance(ctl, 0.2)
    assert not ctl.order
    ctl.accepting = True
    ctl.excluded = lambda veh: veh == "main.0"
    sim.add("ramp.0", "ramp", -300.0)
    sim.advance(ctl, 0.2)
    assert [e.veh for e in ctl.order] == ["ramp.0"]
    assert not ctl.idle


def test_virtual_platoon_follows_the_projection_and_swaps_when_passed() -> None:
    """main.0, mapped after ramp.0, keeps CC0 + CC1 v to ramp.0's projection; one that passed it swaps."""
    spec = VirtualPlatoonSpec()
    sim, ctl = FakeFacade(), VirtualPlatoonController(spec, PARAMS)
    ctl.start(sim)
    sim.add("ramp.0", "ramp", -390.0)
    sim.add("main.0", "main", -800.0)
    sim.advance(ctl, 12.5)  # main.0 passes -400 m after ramp.0 did, 200 m behind its projection
    assert [e.veh for e in ctl.order] == ["ramp.0", "main.0"]
    for _ in range(90):  # until ramp.0 is 30 m before MP
        sim.advance(ctl, 0.1)
        gap = sim.fleet["ramp.0"].x_m - sim.fleet["main.0"].x_m - PARAMS.length
        assert gap >= PARAMS.cc0 + PARAMS.cc1 * sim.fleet["main.0"].speed_mps - 0.5  # stays behind it
    assert sim.fleet["main.0"].speed_mps < sim.geo.main_speed_mps - 5  # slowed for the projection
    assert ctl.swaps == 0
    # a mainline vehicle mapped behind a ramp vehicle's projection it has already passed swaps with it
    sim2, ctl2 = FakeFacade(), VirtualPlatoonController(spec, PARAMS)
    ctl2.start(sim2)
    sim2.add("ramp.1", "ramp", -390.0)
    sim2.add("main.1", "main", -398.0)  # 8 m behind the projection, closing at 16.7 m/s
    sim2.advance(ctl2, 0.1)
    assert [e.veh for e in ctl2.order] == ["ramp.1", "main.1"]
    sim2.advance(ctl2, 1.0)
    assert [e.veh for e in ctl2.order] == ["main.1", "ramp.1"] and ctl2.swaps == 1


def test_creeping_up_to_a_standing_leader_is_stopped() -> None:
    sim, ctl = FakeFacade(), fifo()
    ctl.start(sim)
    sim.add("ramp.0", "ramp", -600.0, speed_mps=0.0)
    sim.fleet["ramp.0"].command_mps = 0.0  # standing (the test holds it)
    sim.add("ramp.1", "ramp", -600.0 - PARAMS.length - 1.6, speed_mps=0.3)
    sim.fleet["ramp.1"].command_mps = 0.3
    sim.advance(ctl, 0.1)
    assert sim.fleet["ramp.1"].command_mps == 0.0 and ctl.guard.creep_stops == 1
    sim.fleet["ramp.0"].command_mps = 10.0
    sim.advance(ctl, 1.0)
    assert sim.fleet["ramp.1"].command_mps is None  # its leader left: W99's again


def test_one_lane_of_cavs_only() -> None:
    with pytest.raises(ConfigError, match=r"main_lanes = 2.*allowed main_lanes = 1"):
        FifoOptimalController(FifoOptimalSpec(), PARAMS).start(FakeFacade(CorridorGeometry(main_lanes=2)))
    mixed = load_scenario("2C").with_cav_share(0.5)
    for name in ("fifo-optimal", "virtual-platoon"):
        with pytest.raises(ConfigError, match=r"cav_share = 0.5: controller .* allowed cav_share = 1"):
            CONTROLLERS[name](mixed, 1)
    lanes = load_scenario("2L-2C")
    with pytest.raises(ConfigError, match="main_lanes = 2: controller 'virtual-platoon'"):
        CONTROLLERS["virtual-platoon"](lanes, 1)


def test_zones_must_fit_the_corridor() -> None:
    short = dataclasses.replace(load_scenario("2C"), fifo_optimal=FifoOptimalSpec(control_zone_m=680.0))
    with pytest.raises(ConfigError, match=r"control_zone_m = 680 m does not fit .* control_zone_m <= 650"):
        CONTROLLERS["fifo-optimal"](short, 1)
    fast = dataclasses.replace(load_scenario("2C"), fifo_optimal=FifoOptimalSpec(merge_speed_kmh=80.0))
    with pytest.raises(ConfigError, match=r"merge_speed_kmh = 80 exceeds .* allowed \(0, 60\] km/h"):
        CONTROLLERS["fifo-optimal"](fast, 1)
    with pytest.raises(ConfigError, match="range_m = 900 m does not fit"):
        VirtualPlatoonSpec(range_m=900.0).check_corridor(CorridorGeometry())


def test_bad_keys_and_values_name_the_table_and_the_allowed_range() -> None:
    with pytest.raises(ConfigError, match=r"\[fifo_optimal\]: unknown key 'merge_speed'; allowed keys are"):
        load_scenario("2C", overrides=[("fifo_optimal.merge_speed", 50.0)])
    with pytest.raises(ConfigError, match=r"\[virtual_platoon\]\.gap_relax_s: .* allowed \[0\.1, 60\.0\] s"):
        load_scenario("2C", overrides=[("virtual_platoon.gap_relax_s", 0.0)])
    with pytest.raises(ConfigError, match=r"off_mode = 'platoon'; allowed base, virtual-platoon, fifo"):
        load_scenario("2C", overrides=[("adaptive.off_mode", "platoon")])
    with pytest.raises(ConfigError, match=r"compare_with = 'alinea'; allowed off-mode, base"):
        load_scenario("2C", overrides=[("adaptive.compare_with", "alinea")])
    mixed = load_scenario("2C", overrides=[("adaptive.off_mode", "virtual-platoon")]).with_cav_share(0.5)
    with pytest.raises(ConfigError, match=r"'virtual-platoon': .*cav_share = 0.5.*off_mode = 'base'"):
        CONTROLLERS["comc"](mixed, 1)


def test_the_through_lane_makes_room_for_a_ramp_vehicle_past_mp_until_it_has_merged() -> None:
    sim, ctl = FakeFacade(), fifo()
    ctl.start(sim)
    sim.add("ramp.0", "ramp", -5.0)
    sim.refuse_changes.add("ramp.0")
    sim.advance(ctl, 1.5)
    ramp_x = sim.fleet["ramp.0"].x_m
    assert ramp_x > 15.0
    sim.add("main.9", "main", ramp_x - 15.0, speed_mps=30.0)  # past the zone: not in the sequence
    sim.fleet["main.9"].command_mps = 30.0
    sim.advance(ctl, 0.1)
    slowed = sim.fleet["main.9"].command_mps
    assert slowed is not None and 30.0 - 0.1 * 1.0 - 1e-6 <= slowed < 30.0  # at most 1 m/s^2
    assert sim.fleet["main.9"].capped and ctl.summary()["room_steps"] == 1
    sim.refuse_changes.discard("ramp.0")
    sim.fleet["main.9"].x_m += 100.0  # gone ahead: the gap behind is free
    sim.advance(ctl, 0.5)
    assert not sim.on_acceleration_lane("ramp.0")
    assert sim.fleet["main.9"].command_mps is None and sim.fleet["main.9"].safe_speed  # W99's again


def test_a_merge_needs_the_followers_closing_speed_shed_at_b_behind() -> None:
    ctl = fifo()
    # the gap a merger took ahead of a follower 2 m/s faster, at its whole W99 distance, and braked
    # it at 9 m/s^2 (virtual-platoon, 1A, seed 305): now too short
    need = ctl._gap_behind_m(21.62, 19.64)
    assert need > 21.49
    closing = (21.62 - 19.64) ** 2 / (2 * PARAMS.b)
    step = PARAMS.cc1 * PARAMS.a_max * 0.1  # the follower's acceleration over the step to the change
    assert need == pytest.approx(PARAMS.cc0 + PARAMS.cc1 * 21.62 + closing + 1.98 * 0.1 + step)
    assert ctl._gap_behind_m(20.0, 25.0) == pytest.approx(PARAMS.cc0 + PARAMS.cc1 * 20.0 + step)


def test_closing_on_a_standing_leader_stops_gently_behind_it() -> None:
    sim, ctl = FakeFacade(), fifo()
    ctl.start(sim)
    sim.add("main.0", "main", -1500.0, speed_mps=0.0)  # a queue's last vehicle, beyond the zones
    sim.fleet["main.0"].command_mps = 0.0  # standing (the test holds it)
    sim.add("main.1", "main", -1500.0 - PARAMS.length - 6.0, speed_mps=3.0)
    sim.fleet["main.1"].command_mps = 3.0  # W99 would go on at about 1 m/s^2 to CC0 + CC1 v
    sim.advance(ctl, 0.2)  # found in the first step's sweep, commanded from the next
    cmd = sim.fleet["main.1"].command_mps
    assert cmd is not None and 3.0 - PARAMS.b * 0.1 - 1e-9 <= cmd < 3.0  # never braking harder than b
    assert ctl.summary()["approach_stops"] == 1
    sim.advance(ctl, 10.0)
    stood = sim.fleet["main.0"].x_m - sim.fleet["main.1"].x_m - PARAMS.length
    assert sim.fleet["main.1"].speed_mps < 0.01 and stood >= PARAMS.cc0 + 0.5 - 1e-6
    sim.fleet["main.0"].command_mps = None  # the leader moves off
    sim.advance(ctl, 0.5)
    assert sim.fleet["main.1"].command_mps is None  # W99's again


def test_a_vehicle_another_controller_takes_over_is_no_longer_capped() -> None:
    sim, ctl = FakeFacade(), fifo()
    ctl.start(sim)
    sim.add("main.0", "main", -1500.0, speed_mps=0.0)
    sim.fleet["main.0"].command_mps = 0.0
    sim.add("main.1", "main", -1500.0 - PARAMS.length - 6.0, speed_mps=3.0)
    sim.fleet["main.1"].command_mps = 3.0
    sim.advance(ctl, 0.2)
    assert "main.1" in ctl.guard.approaching
    ctl.excluded = lambda veh: veh == "main.1"  # adaptive CoMC's now (a facilitator, a member)
    sim.fleet["main.1"].command_mps = 2.5  # its command
    sim.advance(ctl, 0.1)
    assert "main.1" not in ctl.guard.approaching and sim.fleet["main.1"].command_mps == 2.5


def test_a_handed_back_vehicle_standing_at_the_lane_end_gets_a_stop_from_one_that_can_make_it() -> None:
    sim, ctl = FakeFacade(), fifo()
    ctl.start(sim)
    sim.add("ramp.1", "ramp", -300.0)
    sim.refuse_changes.add("ramp.1")
    sim.fleet["ramp.1"].hold_x_m = 239.0  # SUMO stops it at the lane's end
    sim.advance(ctl, 60.0)
    assert sim.fleet["ramp.1"].speed_mps == 0.0 and sim.on_acceleration_lane("ramp.1")
    assert ctl.log[0].late_merge and ctl.summary()["stranded_rooms"] == 0  # no through lane yet
    end = 239.0 - PARAMS.length
    sim.add("main.near", "main", end - 20.0, speed_mps=10.0)  # cannot stop within 20 m at 1 m/s^2
    sim.add("main.far", "main", end - 100.0, speed_mps=10.0)  # can: 50 m and W99's distance
    for veh in ("main.near", "main.far"):
        sim.fleet[veh].command_mps = 10.0  # W99's speed (the test holds it)
    sim.advance(ctl, 0.1)
    far = sim.fleet["main.far"].command_mps
    assert sim.fleet["main.near"].command_mps == 10.0  # drives by
    assert far is not None and far <= 10.0 + 0.1 * PARAMS.a_max + 1e-9 and sim.fleet["main.far"].capped
    assert ctl.summary()["stranded_rooms"] == 1
    speeds = []
    for _ in range(400):  # the merge still refused: it stops short, braking at 1 m/s^2
        speeds.append(sim.fleet["main.far"].speed_mps)
        sim.advance(ctl, 0.1)
    assert max(a - b for a, b in itertools.pairwise(speeds)) <= 0.1 * 1.0 + 1e-6 and speeds[-1] < 0.01
    stood = sim.fleet["ramp.1"].x_m - PARAMS.length - sim.fleet["main.far"].x_m
    assert PARAMS.cc0 + 3.0 - 0.5 <= stood <= PARAMS.cc0 + 3.0 + 0.5
    sim.refuse_changes.discard("ramp.1")
    sim.advance(ctl, 0.2)
    assert not sim.on_acceleration_lane("ramp.1") and sim.fleet["ramp.1"].lane_changes is LaneChanges.DEFAULT
    assert sim.fleet["main.far"].command_mps is None and sim.fleet["main.far"].safe_speed  # W99's again
    assert ctl.summary()["stranded_rooms"] == 1
