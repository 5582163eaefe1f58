"""CoMC's lane changes on the acceleration lane (:mod:`comc_sim.controllers.comc.merge`), on the fake facade.

The rules that keep a merge safe when the through lane brakes (mixed traffic: a human-driven jam
wave): no change behind a braking leader, one change per decision step, and a late-merging member
drives to its stop instead of slowing to the jam's speed short of it; members miss the gap, and
late mergers change lanes, front first.
"""

from __future__ import annotations

import pytest

from comc_sim.controllers.comc.guards import merge_gap_m
from comc_sim.controllers.comc.merge import Merging
from comc_sim.controllers.comc.platoon import PlatoonDriver
from comc_sim.controllers.comc.queue import place_spacing_m
from comc_sim.controllers.comc.state import Counters, Cycle, CyclePhase, Member, MemberPhase
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for
from fake_facade import FakeFacade

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1800, 500)  # 2C
V_C = PLAN.v_c_mps


def _setup(
    leader_accel_mps2: float, leader_mps: float = V_C, human: bool = True
) -> tuple[FakeFacade, Merging, Member]:
    """A member on the acceleration lane at 5 m, holding v_C; a through-lane vehicle 80 m ahead.

    The through-lane vehicle is human-driven, and the stream mixed, unless ``human`` is false.
    """
    sim = FakeFacade()
    sim.add("ramp.0", "ramp", 5.0, speed_mps=V_C)
    sim.add("main.0", "main", 85.0, speed_mps=leader_mps)
    if human:
        sim.hdvs.add("main.0")
    sim.fleet["main.0"].accel_now_mps2 = leader_accel_mps2
    merging = Merging(PLAN, PARAMS, place_spacing_m(PARAMS.length, PARAMS.cc0), 0.1, Counters())
    merging.mixed = human  # as the controller sets it once a human-driven vehicle has entered
    member = Member("ramp.0", 0, -30.0, 0.0, 1.0, 0.0, phase=MemberPhase.CRUISING, x_est_m=5.0)
    return sim, merging, member


def _changed(sim: FakeFacade, veh: str) -> bool:
    return any(what == "change_lane" and who == veh for _, what, who in sim.log)


def test_a_member_changes_behind_a_leader_holding_its_speed() -> None:
    sim, merging, member = _setup(leader_accel_mps2=0.0)
    merging.merge(sim, member)
    assert _changed(sim, "ramp.0") and member.merge_requested


@pytest.mark.parametrize("accel", [-1.5, -3.0])
def test_no_change_behind_a_braking_leader(accel: float) -> None:
    sim, merging, member = _setup(leader_accel_mps2=accel)
    merging.merge(sim, member)
    assert not _changed(sim, "ramp.0") and not member.merge_requested


@pytest.mark.parametrize("accel", [-1.5, -3.0])
def test_behind_a_braking_cav_the_gap_rule_alone_decides(accel: float) -> None:
    """A CAV brakes at most at b, which the gap rule covers.

    At 100 % CAVs the braking-leader rule made whole platoons miss the created gap (2C, seed 7).
    """
    sim, merging, member = _setup(leader_accel_mps2=accel, human=False)
    merging.merge(sim, member)
    assert _changed(sim, "ramp.0") and member.merge_requested


def test_a_late_member_behind_a_slow_cav_matches_its_speed() -> None:
    """Behind a CAV a late-merging member is slowed to the through lane's speed, as before mixed traffic."""
    sim, merging, member = _setup(leader_accel_mps2=0.0, leader_mps=3.0, human=False)
    member.phase, member.missed_gap, member.safe_speed = MemberPhase.LATE_MERGE, True, True
    merging.merge_late(sim, member)
    assert sim.fleet["ramp.0"].command_mps == pytest.approx(3.0)


def test_far_apart_members_may_change_in_the_same_step() -> None:
    """A late merger retrying at the lane's end does not hold up a member merging at MP."""
    sim, merging, first = _setup(leader_accel_mps2=0.0)
    sim.add("ramp.1", "ramp", 230.0, speed_mps=0.0)  # standing at the lane's end, nothing beside it
    late = Member("ramp.1", 1, -20.0, 0.0, 1.0, 0.0, phase=MemberPhase.LATE_MERGE, x_est_m=230.0)
    late.missed_gap = True
    merging.merge_late(sim, late)
    merging.merge(sim, first)
    assert _changed(sim, "ramp.1") and _changed(sim, "ramp.0")


def _late(sim: FakeFacade, veh: str, x_m: float) -> Member:
    """A member that missed its gap, standing on the acceleration lane at ``x_m``."""
    sim.add(veh, "ramp", x_m, speed_mps=0.0)
    member = Member(veh, 0, -20.0, 0.0, 1.0, 0.0, phase=MemberPhase.LATE_MERGE, x_est_m=x_m)
    member.missed_gap = member.safe_speed = True
    return member


def test_late_mergers_change_lanes_front_first() -> None:
    """The one behind waits while another late merger ahead of it is still on the acceleration lane.

    Else the one ahead could change in front of it just after its own change, and it could not pull
    away from the stream behind it (2200 + 300 veh/h, seed 302, t = 1640 s: five changed within a
    second and the next platoon ran into them).
    """
    sim = FakeFacade()
    merging = Merging(PLAN, PARAMS, place_spacing_m(PARAMS.length, PARAMS.cc0), 0.1, Counters())
    front, rear = _late(sim, "ramp.0", 220.0), _late(sim, "ramp.1", 200.0)
    merging.merge_late(sim, front)  # known to be waiting; the through lane is empty: it changes
    sim.now_s += 1.0
    merging.merge_late(sim, rear)
    assert _changed(sim, "ramp.0") and not _changed(sim, "ramp.1")
    assert merging.late_pending
    sim.fleet["ramp.0"].lane = 1
    sim.fleet["ramp.0"].x_m = 400.0  # changed and gone downstream
    merging.merge_late(sim, front)
    assert front.phase is MemberPhase.DONE
    sim.now_s += 1.0
    merging.merge_late(sim, rear)
    assert _changed(sim, "ramp.1")


def test_one_change_per_decision_step() -> None:
    """Two members with room beside them: the second waits a step (it cannot see the first's change yet)."""
    sim, merging, first = _setup(leader_accel_mps2=0.0)
    sim.add("ramp.1", "ramp", 40.0, speed_mps=V_C)  # ahead on the acceleration lane, room in front
    sim.fleet["main.0"].x_m = 140.0
    second = Member("ramp.1", 1, -20.0, 0.0, 1.0, 0.0, phase=MemberPhase.CRUISING, x_est_m=40.0)
    merging.merge(sim, second)
    merging.merge(sim, first)
    assert _changed(sim, "ramp.1") and not _changed(sim, "ramp.0")
    sim.now_s += 0.1  # the next decision step
    merging.merge(sim, first)
    assert _changed(sim, "ramp.0")


def test_a_late_merging_member_is_not_slowed_to_the_jam_speed() -> None:
    """A member waiting for a late merge beside a slow through lane keeps driving to its stop."""
    sim, merging, member = _setup(leader_accel_mps2=0.0, leader_mps=3.0)
    member.phase, member.missed_gap, member.safe_speed = MemberPhase.LATE_MERGE, True, True
    merging.merge_late(sim, member)
    assert sim.fleet["ramp.0"].hold_x_m is not None  # its stop near the lane's end
    assert sim.fleet["ramp.0"].command_mps is None  # no speed command: it brakes for its stop
    assert not _changed(sim, "ramp.0")


@pytest.mark.parametrize(("leader_mps", "changes"), [(30.0, True), (5.0, False)])
def test_a_late_cav_merger_counts_on_pulling_away_only_if_nothing_slower_is_ahead(
    leader_mps: float, changes: bool
) -> None:
    """Among CAVs a late merger may change with the follower's closing speed shed at 2 b, as it accelerates.

    Behind a through-lane vehicle slower than the follower it cannot pull away, and the follower sheds
    it at b alone (2200 + 300 veh/h, seed 302, t = 1644 s).
    """
    sim = FakeFacade()
    merging = Merging(PLAN, PARAMS, place_spacing_m(PARAMS.length, PARAMS.cc0), 0.1, Counters())
    member = _late(sim, "ramp.0", 200.0)
    follower_mps = 25.0
    free_m = merge_gap_m(follower_mps, 0.0, True, PARAMS, leader_free=True)
    boxed_m = merge_gap_m(follower_mps, 0.0, True, PARAMS, leader_free=False)
    assert boxed_m > free_m + 10.0
    sim.add("main.1", "main", 200.0 - 4.37 - (free_m + boxed_m) / 2, speed_mps=follower_mps)  # gap between
    sim.add("main.0", "main", 300.0, speed_mps=leader_mps)
    merging.merge_late(sim, member)
    assert _changed(sim, "ramp.0") is changes


def _two_members_beside_a_slowing_through_lane() -> tuple[FakeFacade, PlatoonDriver, Cycle]:
    """Two members at h_C on the acceleration lane, each with a through-lane vehicle just ahead.

    The one beside the rear member is slower than v_C by more than 3 m/s (congested), the one
    beside the front member is not (2A, seed 2, t = 6022.7 s: 24.36 and 24.91 m/s, v_C - 3 = 24.74).
    """
    sim = FakeFacade()
    front_x = 40.0
    rear_x = front_x - PARAMS.length - (PARAMS.cc0 + PARAMS.cc1 * V_C)
    for veh, x in (("ramp.464", front_x), ("ramp.465", rear_x)):
        sim.add(veh, "ramp", x, speed_mps=V_C)
        sim.set_safe_speed(veh, False)
        sim.set_speed(veh, V_C)
    sim.add("main.1", "main", front_x + 2.0, speed_mps=V_C - 1.0)  # no room beside the front member
    sim.add("main.2", "main", rear_x + 1.0, speed_mps=V_C - 4.0)  # congested beside the rear one
    counters = Counters()
    merging = Merging(PLAN, PARAMS, place_spacing_m(PARAMS.length, PARAMS.cc0), 0.1, counters)
    driver = PlatoonDriver(PLAN, PARAMS, merging, counters)
    members = [
        Member(veh, j, -300.0, 0.0, 1.0, 0.0, phase=MemberPhase.CRUISING, x_est_m=sim.x_m(veh))
        for j, veh in enumerate(("ramp.464", "ramp.465"))
    ]
    cycle = Cycle(0, 0.0, "main.0", [], 2, phase=CyclePhase.RELEASED, members=members)
    return sim, driver, cycle


def test_members_miss_the_gap_front_first() -> None:
    """The rear member beside a congested through lane goes on looking while the one ahead does.

    The stops near the lane's end are taken in the order members miss: missed first, the rear
    member would take the first stop, and the one ahead a stop behind it.
    """
    sim, driver, cycle = _two_members_beside_a_slowing_through_lane()
    front, rear = cycle.members
    driver.steer(sim, sim.time_s(), 0.1, cycle, slow=True)
    assert front.phase is MemberPhase.CRUISING
    assert rear.phase is MemberPhase.CRUISING and sim.fleet["ramp.465"].hold_x_m is None
    sim.fleet["ramp.464"].x_m = 130.0  # its braking distance plus 20 m is all that is left: it misses
    driver.steer(sim, sim.time_s(), 0.1, cycle, slow=True)
    assert front.phase is MemberPhase.LATE_MERGE and rear.phase is MemberPhase.LATE_MERGE
    front_stop, rear_stop = sim.fleet["ramp.464"].hold_x_m, sim.fleet["ramp.465"].hold_x_m
    assert front_stop is not None and rear_stop is not None and rear_stop < front_stop
