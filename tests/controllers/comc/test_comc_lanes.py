"""CoMC's multi-lane rules on the fake facade: lane locks, the protected gap, courtesy changes."""

from __future__ import annotations

import math

import pytest

from comc_sim.config import ConfigError
from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.base import LaneChanges
from comc_sim.controllers.comc.lanes import (
    COURTESY_MIN_ZONE_M,
    ENTRY_CLEAR_M,
    Courtesy,
    GapProtection,
    LaneCounters,
    LaneDiscipline,
    MultiLane,
    courtesy_zone_m,
)
from comc_sim.controllers.comc.locks import LaneLocks
from comc_sim.controllers.comc.state import Cycle, CyclePhase, FacilitatorState, Member
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.corridor.scenario import load_scenario
from comc_sim.planner.multilane import plan_lanes
from fake_facade import FakeFacade

TWO_LANES = CorridorGeometry(main_lanes=2)


def released_cycle(facilitator: str, leader: str | None, members: tuple[str, ...] = ()) -> Cycle:
    """A cycle whose F has just passed SC."""
    cycle = Cycle(index=0, appointed_s=0.0, facilitator=facilitator, declined=[], waiting_at_appointment=0)
    cycle.phase = CyclePhase.RELEASED
    cycle.facilitator_state = FacilitatorState.CHAINED
    cycle.facilitator_leader = leader
    cycle.members = [Member(veh, j, 50.0, 0.0, 1.0, 10.0) for j, veh in enumerate(members)]
    return cycle


def test_a_lock_suspends_own_changes_until_its_last_reason_is_dropped() -> None:
    sim = FakeFacade(TWO_LANES)
    sim.add("main.0", "main", -500.0)
    locks = LaneLocks()
    locks.lock(sim, "main.0", "courtesy")
    locks.lock(sim, "main.0", "gap")
    assert sim.fleet["main.0"].lane_changes is LaneChanges.COURTEOUS
    assert not sim.drift("main.0", 1)
    locks.unlock(sim, "main.0", "gap")
    assert sim.fleet["main.0"].lane_changes is LaneChanges.COURTEOUS
    locks.unlock(sim, "main.0", "gap")  # a reason dropped twice changes nothing
    locks.unlock(sim, "main.0", "courtesy")
    assert sim.fleet["main.0"].lane_changes is LaneChanges.DEFAULT
    assert sim.drift("main.0", 1)


def test_left_lane_vehicles_beside_the_gap_keep_their_lane_and_get_it_back_once_past() -> None:
    sim = FakeFacade(TWO_LANES)
    sim.add("main.f", "main", -300.0)  # F, 300 m before MP
    sim.add("main.l", "main", -150.0)  # its leader at SC
    sim.add("main.beside", "main", -200.0, main_lane=1)
    sim.add("main.behind", "main", -340.0, main_lane=1)  # more than 10 m behind F
    sim.add("main.ahead", "main", -100.0, main_lane=1)  # past the leader
    counters = LaneCounters()
    gaps = GapProtection(LaneLocks(), counters)
    cycle = released_cycle("main.f", "main.l")
    gaps.step(sim, [cycle])
    assert sim.fleet["main.beside"].lane_changes is LaneChanges.COURTEOUS
    assert not sim.drift("main.beside", 0)
    for free in ("main.behind", "main.ahead"):
        assert sim.fleet[free].lane_changes is LaneChanges.DEFAULT
    assert counters.gap_held_vehicles == 1
    sim.fleet["main.beside"].x_m = -400.0  # fell back behind F
    gaps.step(sim, [cycle])
    assert sim.fleet["main.beside"].lane_changes is LaneChanges.DEFAULT
    sim.fleet["main.behind"].x_m = -250.0  # now beside
    gaps.step(sim, [cycle])
    assert sim.fleet["main.behind"].lane_changes is LaneChanges.COURTEOUS
    cycle.facilitator_state = FacilitatorState.DONE  # F at EM: the protection ends
    gaps.step(sim, [cycle])
    assert sim.fleet["main.behind"].lane_changes is LaneChanges.DEFAULT
    assert counters.gap_intrusions == 0


def test_a_vehicle_that_appears_in_the_gap_is_an_intrusion_and_members_are_not() -> None:
    sim = FakeFacade(TWO_LANES)
    sim.add("main.f", "main", -300.0)
    sim.add("main.l", "main", -150.0)
    counters = LaneCounters()
    gaps = GapProtection(LaneLocks(), counters)
    cycle = released_cycle("main.f", "main.l", members=("ramp.0",))
    gaps.step(sim, [cycle])
    sim.add("ramp.0", "ramp", -250.0)  # a member, merged into the gap (the fake's ramp is lane 0)
    sim.fleet["ramp.0"].lane = 1
    sim.add("main.x", "main", -220.0)  # changed in from lane 1 (the fake has it appear there)
    gaps.step(sim, [cycle])
    gaps.step(sim, [cycle])
    assert counters.gap_intrusions == 1
    assert counters.intruders == ["main.x"]


def test_lane_one_keeps_off_the_merge_lane_from_the_zone_start_to_em() -> None:
    sim = FakeFacade(TWO_LANES)
    sim.add("main.up", "main", -1800.0, main_lane=1)  # upstream of the stretch
    sim.add("main.in", "main", -900.0, main_lane=1)
    sim.add("main.merge", "main", -900.0)  # on the merge lane: free to move left
    counters = LaneCounters()
    discipline = LaneDiscipline(-1700.0, 300.0, LaneLocks(), counters)
    discipline.step(sim)
    assert not sim.drift("main.in", 0)
    assert sim.drift("main.merge", 1) and sim.drift("main.merge", 0)
    assert sim.fleet["main.up"].lane_changes is LaneChanges.DEFAULT
    sim.fleet["main.up"].x_m, sim.fleet["main.in"].x_m = -1650.0, 320.0  # one in, one past EM
    discipline.step(sim)
    assert sim.fleet["main.up"].lane_changes is LaneChanges.COURTEOUS
    assert sim.drift("main.in", 0)
    assert counters.discipline_held == 2  # main.in, then main.up (main.merge was back on lane 0 by then)


RESERVED: set[str] = set()
"""Vehicles a test's courtesy has reserved (not to be asked to facilitate)."""


def reserve(veh: str, on: bool) -> None:
    (RESERVED.add if on else RESERVED.discard)(veh)


def courtesy_at(sim: FakeFacade, rate_vph: float, counters: LaneCounters) -> Courtesy:
    RESERVED.clear()
    return Courtesy(
        rate_vph, (-1700.0, -1300.0), 300.0, LaneLocks(), counters, lambda v: v == "main.f", reserve
    )


def test_courtesy_asks_at_its_rate_in_the_zone_and_the_movers_keep_lane_one_to_em() -> None:
    sim = FakeFacade(TWO_LANES)
    for i, x in enumerate((-1650.0, -1600.0, -1550.0, -1000.0, -1800.0)):
        sim.add(f"main.{i}", "main", x)
    counters = LaneCounters()
    courtesy = courtesy_at(sim, 3600.0, counters)  # one a second
    courtesy.step(sim, 0.0, 0.6)
    assert counters.courtesy_asked == 0  # nothing earned yet
    courtesy.step(sim, 1.0, 0.6)
    assert counters.courtesy_asked == 1
    assert sim.main_lane("main.0") == 1  # the most upstream vehicle in the zone moved
    assert {"main.0"} == RESERVED  # not to facilitate while asked
    assert sim.fleet["main.0"].lane_changes is LaneChanges.COURTEOUS
    courtesy.step(sim, 2.0, 0.6)
    assert counters.courtesy_moved == 1 and counters.courtesy_asked == 2
    assert {"main.1"} == RESERVED  # main.0 has moved: off the merge lane, no longer reserved
    assert sim.main_lane("main.3") == 0 and sim.main_lane("main.4") == 0  # outside the zone: never asked
    sim.fleet["main.0"].x_m = 310.0  # past EM
    courtesy.step(sim, 2.5, 0.6)
    assert sim.fleet["main.0"].lane_changes is LaneChanges.DEFAULT
    assert "main.0" not in courtesy.moved


def test_a_courtesy_request_without_room_is_given_up_at_the_zone_end_and_earned_again() -> None:
    sim = FakeFacade(TWO_LANES)
    sim.add("main.0", "main", -1650.0)
    sim.refuse_changes.add("main.0")
    counters = LaneCounters()
    courtesy = courtesy_at(sim, 1800.0, counters)
    courtesy.step(sim, 0.0, 0.6)
    courtesy.step(sim, 2.0, 0.6)
    assert counters.courtesy_asked == 1
    sim.fleet["main.0"].x_m = -1290.0  # past the zone's end, still on the merge lane
    courtesy.step(sim, 2.5, 0.6)
    assert counters.courtesy_failed == 1 and not courtesy.pending
    assert not RESERVED  # given up: it may facilitate again
    assert sim.fleet["main.0"].lane_changes is LaneChanges.DEFAULT
    sim.add("main.1", "main", -1600.0)
    courtesy.step(sim, 2.6, 0.6)  # the failed move's credit came back: asked at once
    assert counters.courtesy_asked == 2


def test_courtesy_never_asks_f_or_a_human_driver() -> None:
    sim = FakeFacade(TWO_LANES)
    sim.add("main.f", "main", -1650.0)
    sim.add("main.h", "main", -1600.0)
    sim.hdvs.add("main.h")
    counters = LaneCounters()
    courtesy = courtesy_at(sim, 3600.0, counters)
    courtesy.step(sim, 0.0, 0.6)
    courtesy.step(sim, 2.0, 0.6)
    assert counters.courtesy_asked == 0


def test_switched_off_every_held_vehicle_gets_its_lane_changes_back_and_the_rules_resume() -> None:
    sim = FakeFacade(TWO_LANES)
    sim.add("main.left", "main", -900.0, main_lane=1)
    sim.add("main.0", "main", -1650.0)
    sim.refuse_changes.add("main.0")  # no gap on lane 1: its request stays pending
    lanes = MultiLane(2, 3600.0)
    RESERVED.clear()
    lanes.start((-1700.0, -1300.0), 2000.0, 300.0, lambda v: False, reserve)
    for now in (0.0, 2.0):
        lanes.step(sim, now, [], slow=True, request_s=0.6)
    assert sim.fleet["main.left"].lane_changes is LaneChanges.COURTEOUS  # the discipline holds it
    assert lanes.counters.courtesy_asked == 1 and {"main.0"} == RESERVED
    lanes.pause(sim)
    assert sim.fleet["main.left"].lane_changes is LaneChanges.DEFAULT
    assert sim.fleet["main.0"].lane_changes is LaneChanges.DEFAULT
    assert not RESERVED and lanes.courtesy is not None and not lanes.courtesy.pending
    assert lanes.counters.courtesy_failed == 0  # given up by the switch, not for want of a gap
    sim.add("main.1", "main", -1600.0)
    lanes.step(sim, 500.0, [], slow=True, request_s=0.6)  # on again, long after: no credit piled up
    assert sim.fleet["main.left"].lane_changes is LaneChanges.COURTEOUS
    assert lanes.counters.courtesy_asked == 1
    lanes.step(sim, 501.0, [], slow=True, request_s=0.6)  # earned again at the rate
    assert lanes.counters.courtesy_asked == 2 and "main.1" in RESERVED


def test_a_new_plan_moves_the_courtesy_zone_and_rate_and_keeps_pending_requests_reserved() -> None:
    lanes = MultiLane(2, 0.0)
    RESERVED.clear()
    lanes.start((-1700.0, -1300.0), 2000.0, 300.0, lambda v: False, reserve)
    assert lanes.courtesy is None  # the first plan moved nobody
    lanes.replan((-1500.0, -1100.0), 400.0)
    assert lanes.courtesy is not None and lanes.courtesy.zone_m == (-1500.0, -1100.0)
    assert lanes.courtesy.rate_vph == 400.0 and lanes.summary()["courtesy_off_reason"] == ""
    lanes.courtesy.pending["main.7"] = 10.0
    later: set[str] = set()
    lanes.courtesy.reserve = lambda v, on: (later.add if on else later.discard)(v)  # the next plan's F draws
    lanes.replan((-1600.0, -1200.0), 300.0)
    assert later == {"main.7"} and lanes.courtesy.rate_vph == 300.0
    lanes.replan(None, 300.0)
    assert lanes.courtesy.rate_vph == 0.0 and "no room" in str(lanes.summary()["courtesy_off_reason"])


def test_courtesy_zone_fits_upstream_of_f_braking_or_is_left_out() -> None:
    assert courtesy_zone_m(-1100.0, 2000.0, 400.0, 200.0) == (-1700.0, -1300.0)
    assert courtesy_zone_m(-1500.0, 2000.0, 400.0, 200.0) == (-2000.0 + ENTRY_CLEAR_M, -1700.0)
    assert courtesy_zone_m(-1900.0 + COURTESY_MIN_ZONE_M, 2000.0, 400.0, 0.0) == (-1900.0, -1850.0)
    assert courtesy_zone_m(-1901.0 + COURTESY_MIN_ZONE_M, 2000.0, 400.0, 0.0) is None


def test_multilane_summary_says_why_courtesy_is_off() -> None:
    assert MultiLane(2, 0.0).summary()["courtesy_off_reason"] == "the plan moves nobody"
    lanes = MultiLane(2, 500.0)
    lanes.start(None, 2000.0, 300.0, lambda v: False, lambda v, on: None)
    assert lanes.courtesy is None
    assert "no room" in str(lanes.summary()["courtesy_off_reason"])
    assert math.isnan(float(str(lanes.summary()["courtesy_zone_from_m"])))


def test_comc_oracle_plans_the_merge_lane_with_and_without_courtesy() -> None:
    sc = load_scenario("2L-2C")
    ctrl = CONTROLLERS["comc-oracle"](sc, 1)
    expected = plan_lanes(sc.planner_params(), [1800.0, 1800.0], 500.0)
    assert ctrl.lanes is not None and ctrl.lanes.courtesy_vph == pytest.approx(expected.courtesy_vph)  # type: ignore[attr-defined]
    assert ctrl.plan == expected.merge  # type: ignore[attr-defined]
    off = CONTROLLERS["comc-oracle"](load_scenario("2L-2C", overrides=[("comc.courtesy", False)]), 1)
    assert off.lanes.courtesy_vph == 0.0  # type: ignore[attr-defined]
    assert off.plan.n > ctrl.plan.n  # type: ignore[attr-defined]
    shares = load_scenario("2L-2C", overrides=[("comc.plan_lane_shares", [0.7, 0.3])])
    lopsided = CONTROLLERS["comc-oracle"](shares, 1)
    assert lopsided.lanes.courtesy_vph > ctrl.lanes.courtesy_vph  # type: ignore[attr-defined]


def test_one_lane_comc_has_no_lane_rules() -> None:
    ctrl = CONTROLLERS["comc-oracle"](load_scenario("2C"), 1)
    assert ctrl.lanes is None  # type: ignore[attr-defined]
    assert "courtesy_asked" not in ctrl.summary()


@pytest.mark.parametrize(
    ("controller", "overrides", "words"),
    [
        ("comc", [("demand.cav_share", 0.5)], "needs every vehicle to be a CAV"),
        ("comc-oracle", [("demand.cav_share", 0.5)], "needs every vehicle to be a CAV"),
    ],
)
def test_what_comc_refuses_on_more_lanes(
    controller: str, overrides: list[tuple[str, object]], words: str
) -> None:
    with pytest.raises(ConfigError, match=words):
        CONTROLLERS[controller](load_scenario("2L-2C", overrides=overrides), 1)


def test_plan_lane_shares_must_match_the_lanes() -> None:
    with pytest.raises(ConfigError, match="plan_lane_shares: 3 shares"):
        load_scenario("2L-2C", overrides=[("comc.plan_lane_shares", [0.5, 0.3, 0.2])])
    with pytest.raises(ConfigError, match="add up to"):
        load_scenario("2L-2C", overrides=[("comc.plan_lane_shares", [0.5, 0.3])])
