"""Vehicles that leave the controller's hands, and a queue longer than the ramp, on the fake facade.

SUMO teleports a vehicle stuck too long (``time-to-teleport``); it may then arrive. The controller
drops such a vehicle from the queue, its cycle and F's role and counts it (``vehicles_lost``). A
queue place behind the ramp's entry is no stop: the vehicle is counted (``queue_overflow``) and held
once its place is on the ramp.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from comc_sim.controllers.comc import CoMCController
from comc_sim.controllers.comc.state import BEFORE_SC, CyclePhase, FacilitatorState, Member, MemberPhase
from comc_sim.corridor.scenario import CoMCSpec
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for
from fake_facade import FakeFacade

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1600, 300)  # n = 4, S = 256 m, d = 633 m


def controller() -> CoMCController:
    return CoMCController(PLAN, PARAMS, 7, CoMCSpec(extra_members=10))


def ramp_queue(sim: FakeFacade, count: int) -> None:
    """``count`` ramp vehicles arriving 150 m apart, the first close to the waiting position."""
    for i in range(count):
        sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 60.0 - 150.0 * i)


def started(sim: FakeFacade, until: Callable[[CoMCController], bool]) -> CoMCController:
    """Four queued ramp vehicles, a mainline stream, and the controller run until ``until`` holds."""
    ctl = controller()
    ramp_queue(sim, 4)
    sim.add_mainline(30, first_x_m=-1500.0, spacing_m=80.0)
    ctl.start(sim)
    while not until(ctl):
        sim.advance(ctl, 0.1)
        assert sim.now_s < 200.0
    return ctl


def test_a_teleported_queue_vehicle_is_dropped_and_the_queue_moves_up() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 3)
    ctl.start(sim)
    sim.advance(ctl, 60.0)
    assert ctl.queue.waiting(sim) == 3
    sim.remove("ramp.1")  # SUMO teleported it (the fake raises for an unknown vehicle, as SUMO does)
    sim.advance(ctl, 30.0)
    assert ctl.queue.vehicles == ["ramp.0", "ramp.2"]
    assert sim.fleet["ramp.2"].hold_x_m == pytest.approx(ctl.place_x_m(1))  # moved up into its place
    assert ctl.queue.waiting(sim) == 2
    assert ctl.summary()["vehicles_lost"] == 1


def test_a_teleported_member_is_dropped_and_its_cycle_finishes() -> None:
    sim = FakeFacade()
    ctl = started(sim, lambda c: bool(c.cycles) and c.cycles[0].phase is CyclePhase.RELEASED)
    cycle = ctl.cycles[0]
    sim.remove(cycle.members[2].veh)
    sim.advance(ctl, 150.0)
    assert cycle.members[2].phase is MemberPhase.DONE and cycle.members[2].missed_gap
    assert cycle.phase is CyclePhase.FINISHED
    assert ctl.summary()["vehicles_lost"] == 1


def test_a_teleported_facilitator_calls_its_cycle_off_before_sc() -> None:
    sim = FakeFacade()
    ctl = started(sim, lambda c: bool(c.cycles))
    cycle = ctl.cycles[0]
    assert cycle.phase in BEFORE_SC
    sim.remove(cycle.facilitator)
    sim.advance(ctl, 0.1)
    assert cycle.phase is CyclePhase.ABORTED
    assert ctl.summary()["vehicles_lost"] == 1
    assert ctl.queue.vehicles == ["ramp.0", "ramp.1", "ramp.2", "ramp.3"]  # nobody was released


def test_arrivals_after_hand_back_are_not_counted_as_lost() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 4)
    sim.add_mainline(30, first_x_m=-1500.0, spacing_m=80.0)
    ctl.start(sim)
    sim.advance(ctl, 300.0)  # the platoon merged, was handed back at EM and left the corridor
    assert ctl.cycles[0].phase is CyclePhase.FINISHED
    assert not any(m.veh in sim.fleet for m in ctl.cycles[0].members)
    assert ctl.summary()["vehicles_lost"] == 0


def test_a_queue_longer_than_the_ramp_is_counted_not_raised() -> None:
    sim, ctl = FakeFacade(), controller()
    ctl.start(sim)
    on_ramp = sum(ctl.place_x_m(k) > -sim.geo.ramp_m for k in range(200))
    count = on_ramp + 3
    for i in range(count):  # one every 2 s at the ramp's entry; no mainline, so nobody is released
        sim.add(f"ramp.{i}", "ramp", -sim.geo.ramp_m + 1.0)
        sim.advance(ctl, 2.0)
    sim.advance(ctl, 120.0)
    summary = ctl.summary()
    assert summary["queue_overflow"] == 3
    overflow = [f"ramp.{i}" for i in range(on_ramp, count)]
    assert all(sim.fleet[veh].hold_x_m is None for veh in overflow)  # not held: no place on the ramp
    sim.remove(f"ramp.{on_ramp - 1}")  # the last place comes free: the first overflowed vehicle takes it
    sim.advance(ctl, 120.0)
    assert sim.fleet[overflow[0]].hold_x_m == pytest.approx(ctl.place_x_m(on_ramp - 1))
    assert sim.fleet[overflow[1]].hold_x_m is None


def with_a_late_merger(sim: FakeFacade, ctl: CoMCController) -> None:
    """A queue of four, a mainline stream, and an earlier cycle's member waiting to merge late; started."""
    ramp_queue(sim, 4)
    sim.add_mainline(30, first_x_m=-1500.0, spacing_m=80.0)
    sim.add("ramp.99", "ramp", 200.0, speed_mps=0.0)  # an earlier cycle's member, waiting at the lane's end
    sim.add("main.99", "main", 195.0)  # beside it on the through lane: no gap to merge into
    late = Member("ramp.99", 0, -30.0, 0.0, 1.0, 0.0, phase=MemberPhase.LATE_MERGE, x_est_m=200.0)
    late.missed_gap = late.safe_speed = True
    ctl.start(sim)
    ctl.merging.merge_late(sim, late)
    assert ctl.merging.late_pending


def test_a_cycle_is_called_off_while_an_earlier_member_waits_to_merge_late() -> None:
    sim, ctl = FakeFacade(), controller()
    with_a_late_merger(sim, ctl)
    sim.advance(ctl, 100.0)
    cycle = ctl.cycles[0]
    assert cycle.phase is CyclePhase.ABORTED and not cycle.members
    assert ctl.summary()["late_merge_call_offs"] >= 1


def test_with_late_merge_gap_f_makes_its_gap_for_the_late_merger_and_nobody_is_released() -> None:
    sim = FakeFacade()
    ctl = CoMCController(PLAN, PARAMS, 7, CoMCSpec(extra_members=10, late_merge_gap=True))
    with_a_late_merger(sim, ctl)
    while not ctl.cycles or ctl.cycles[0].phase in BEFORE_SC:
        sim.advance(ctl, 0.1)
        assert sim.now_s < 200.0
    sim.advance(ctl, 5.0)
    cycle = ctl.cycles[0]
    assert cycle.late_merge_gap and not cycle.members
    assert cycle.phase is CyclePhase.RELEASED  # not called off: F holds v_C to EM
    f = sim.fleet[cycle.facilitator]
    assert f.speed_mps == pytest.approx(PLAN.v_c_mps, abs=0.05)
    assert f.safe_speed and f.capped  # no platoon at h_C behind which F must hold v_C exactly
    assert cycle.facilitator_state is FacilitatorState.SAFE
    sim.advance(ctl, 100.0)
    assert cycle.phase is CyclePhase.FINISHED
    assert ctl.queue.vehicles[:4] == ["ramp.0", "ramp.1", "ramp.2", "ramp.3"]  # the platoon still waits
    summary = ctl.summary()
    assert summary["late_merge_gaps"] == summary["late_merge_call_offs"] >= 1
    assert summary["cycles_aborted"] == 0 and summary["cycles"] == 0  # no platoon released, none aborted
    table = ctl.tables()["cycles"]
    assert bool(table["late_merge_gap"].iloc[0]) and table["platoon_size"].iloc[0] == 0
