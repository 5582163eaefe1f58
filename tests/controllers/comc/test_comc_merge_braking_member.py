"""Mixed traffic: a late-merging member does not change in front of a faster follower it would slow.

2B, 40 % CAVs, seed 2, t = 2215-2222 s: a CAV member that had missed the gap braked at 1.7 m/s^2
behind a human-driven jam wave and changed in front of F at 7 against 24 m/s with 85 m between
them; the gap rule behind (closing speed shed at 2 b, as if the member accelerated) accepted it,
and F, decelerating at b, hit it at 5.3 m/s. 2B, 80 %, seed 1, t = 384.7 s: one changed at 16.4 m/s
42.6 m in front of F at 20.1 m/s and 43.6 m behind a vehicle at 4.4 m/s; F hit it at 2.4 m/s.
"""

from __future__ import annotations

import pytest

from comc_sim.controllers.comc.guards import merge_gap_m
from comc_sim.controllers.comc.merge import Merging
from comc_sim.controllers.comc.queue import place_spacing_m
from comc_sim.controllers.comc.state import Counters, Member, MemberPhase
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for
from fake_facade import FakeFacade

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1800, 400)  # 2B


def _late_member_before_f(member_accel_mps2: float, mixed: bool) -> tuple[FakeFacade, Merging, Member]:
    """The collision's state one second before the change: member at 195.6 m, 7.06 m/s; F at 105.9 m."""
    sim = FakeFacade()
    sim.add("ramp.100", "ramp", 195.6, speed_mps=7.06)
    sim.fleet["ramp.100"].accel_now_mps2 = member_accel_mps2
    sim.add("main.1005", "main", 105.9, speed_mps=24.3)  # F, a CAV, on the through lane
    merging = Merging(PLAN, PARAMS, place_spacing_m(PARAMS.length, PARAMS.cc0), 0.1, Counters())
    merging.mixed = mixed
    member = Member("ramp.100", 1, -20.0, 0.0, 1.0, 0.0, phase=MemberPhase.LATE_MERGE, x_est_m=195.6)
    member.missed_gap, member.safe_speed = True, True
    return sim, merging, member


def _changed(sim: FakeFacade, veh: str) -> bool:
    return any(what == "change_lane" and who == veh for _, what, who in sim.log)


def test_the_gap_behind_alone_would_let_it_change() -> None:
    sim, merging, member = _late_member_before_f(member_accel_mps2=0.0, mixed=True)
    merging.merge_late(sim, member)
    assert _changed(sim, "ramp.100")


@pytest.mark.parametrize("accel", [-1.7, -2.75])
def test_a_braking_late_member_waits_in_mixed_traffic(accel: float) -> None:
    sim, merging, member = _late_member_before_f(member_accel_mps2=accel, mixed=True)
    merging.merge_late(sim, member)
    assert not _changed(sim, "ramp.100")


def test_among_cavs_only_the_gap_rule_decides() -> None:
    """At 100 % CAVs the rule does not apply (the merge rules there are unchanged)."""
    sim, merging, member = _late_member_before_f(member_accel_mps2=-1.7, mixed=False)
    merging.merge_late(sim, member)
    assert _changed(sim, "ramp.100")


def test_a_braking_member_with_a_slower_follower_may_change() -> None:
    sim, merging, member = _late_member_before_f(member_accel_mps2=-1.7, mixed=True)
    sim.fleet["main.1005"].speed_mps = 5.0
    merging.merge_late(sim, member)
    assert _changed(sim, "ramp.100")


def _late_member_between(ahead_mps: float) -> tuple[FakeFacade, Merging, Member]:
    """2B, 80 %, seed 1, t = 384.7 s: F 42.6 m behind at 20.1 m/s, a vehicle 43.6 m ahead."""
    sim = FakeFacade()
    sim.add("ramp.23", "ramp", 100.0, speed_mps=16.41)
    sim.fleet["ramp.23"].accel_now_mps2 = -0.26
    sim.add("main.150", "main", 100.0 - 4.37 - 42.6, speed_mps=20.1)  # F
    sim.add("ramp.18", "main", 100.0 + 4.37 + 43.6, speed_mps=ahead_mps)  # merged before, on the through lane
    merging = Merging(PLAN, PARAMS, place_spacing_m(PARAMS.length, PARAMS.cc0), 0.1, Counters())
    merging.mixed = True
    member = Member("ramp.23", 7, -20.0, 0.0, 1.0, 0.0, phase=MemberPhase.LATE_MERGE, x_est_m=100.0)
    member.missed_gap, member.safe_speed = True, True
    return sim, merging, member


def test_the_follower_must_shed_the_speed_of_the_new_leader() -> None:
    assert merge_gap_m(20.1, 16.41, True, PARAMS) < 42.6  # the rule among CAVs would let it change
    sim, merging, member = _late_member_between(ahead_mps=4.4)
    merging.merge_late(sim, member)
    assert not _changed(sim, "ramp.23")


def test_a_gap_between_two_vehicles_at_its_speed_is_free() -> None:
    sim, merging, member = _late_member_between(ahead_mps=16.41)
    merging.merge_late(sim, member)
    assert _changed(sim, "ramp.23")
