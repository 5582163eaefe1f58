"""The adaptive controller against the fake facade: off at 1A's demand, on at 2C's, hand-back, swaps."""

from __future__ import annotations

import math

import pytest

from comc_sim.controllers.adaptive import AdaptiveCoMCController
from comc_sim.controllers.adaptive.activation import BenefitMap
from comc_sim.controllers.adaptive.controller import MAIN_LOOP, RAMP_LOOP, Mode
from comc_sim.controllers.adaptive.estimator import Interval
from comc_sim.controllers.adaptive.room import ramp_places
from comc_sim.controllers.adaptive.warm import Prior
from comc_sim.controllers.base import LaneChanges
from comc_sim.controllers.comc import CoMCController
from comc_sim.controllers.comc.replan import hand_back_queue, settle_wait_position, swap_plan
from comc_sim.corridor.adaptive_spec import AdaptiveSpec
from comc_sim.corridor.scenario import CoMCSpec
from comc_sim.experiments.adaptive_results import mode_at
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for
from comc_sim.planner.multilane import plan_lanes
from fake_facade import FakeFacade

PARAMS = default_params()


def adaptive(**spec: float) -> AdaptiveCoMCController:
    """The controller counting the ramp at its loop (the tests set loop counts)."""
    spec.setdefault("ramp_entry_count", False)
    return AdaptiveCoMCController(PARAMS, 3, CoMCSpec(), AdaptiveSpec(**spec))  # type: ignore[arg-type]


def counting(sim: FakeFacade, main_per_min: int, ramp_per_min: int) -> None:
    sim.loop_counts = {MAIN_LOOP: main_per_min, RAMP_LOOP: ramp_per_min}
    sim.loop_speeds_mps = {MAIN_LOOP: 33.3, RAMP_LOOP: 16.7}


def test_the_loops_are_upstream_on_the_mainline_and_at_the_ramp_entry() -> None:
    loops = {loop.loop_id: loop for loop in adaptive().needs.loops}
    assert (loops[MAIN_LOOP].stream, loops[MAIN_LOOP].x_m) == ("main", -1500.0)
    assert (loops[RAMP_LOOP].stream, loops[RAMP_LOOP].x_m) == ("ramp", -690.0)
    assert {loop.period_s for loop in loops.values()} == {60.0}


def test_at_1a_demand_comc_stays_off_and_nobody_is_held() -> None:
    sim, ctl = FakeFacade(), adaptive()
    counting(sim, 27, 5)  # 1620 + 300 veh/h: 1A, where CoMC costs delay
    ctl.start(sim)
    sim.advance(ctl, 900.0)
    sim.add("ramp.0", "ramp", -650.0)
    sim.advance(ctl, 60.0)
    assert ctl.mode is Mode.INACTIVE and ctl.comc is None
    assert not [e for e in sim.log if e[1] == "hold"]
    trace = ctl.tables()["plan_trace"]
    assert len(trace) == 13  # a decision a minute from 180.5 s to 900.5 s (the warm-up minute not counted)
    assert trace["main_est_vph"].iloc[-1] == pytest.approx(1620.0)
    assert trace["ramp_est_vph"].iloc[-1] == pytest.approx(300.0)
    assert (trace["mode"] == "inactive").all()
    assert (trace["benefit_low_s"] < 1.0).all()


def test_at_2c_demand_comc_switches_on_with_the_estimated_plan() -> None:
    sim, ctl = FakeFacade(), adaptive(activation_z=0.9)  # the switch-on mechanics, at a lower z
    counting(sim, 30, 8)  # 1800 + 480 veh/h
    ctl.start(sim)
    sim.advance(ctl, 200.0)  # first decision at 180.5 s: 120 s of counts, too uncertain (-3.9 s)
    assert ctl.mode is Mode.INACTIVE
    sim.advance(ctl, 50.0)  # at 240.5 s, 180 s of counts: benefit 7.2 s at the cautious flows
    assert ctl.mode is Mode.ACTIVE and ctl.comc is not None
    assert ctl.comc.plan == plan_for(PARAMS, 1800.0, 480.0)
    sim.add("ramp.0", "ramp", -650.0)
    sim.advance(ctl, 1.0)
    assert ("hold" in {e[1] for e in sim.log if e[2] == "ramp.0"})


def test_switching_off_releases_the_queue_and_leaves_new_arrivals_alone() -> None:
    sim, ctl = FakeFacade(), adaptive(min_switch_dwell_s=0.0, activation_z=0.75)
    counting(sim, 30, 8)
    ctl.start(sim)
    sim.advance(ctl, 250.0)
    for i in range(3):  # fewer than n: they queue and wait
        sim.add(f"ramp.{i}", "ramp", -650.0 - 40.0 * i)
    sim.advance(ctl, 60.0)
    assert ctl.comc is not None and len(ctl.comc.queue.vehicles) == 3
    counting(sim, 20, 2)  # 1200 + 120 veh/h: no benefit
    sim.advance(ctl, 900.0)
    assert ctl.mode is Mode.INACTIVE and ctl.handed_back == 3
    assert ctl.comc.queue.vehicles == []
    for i in range(3):
        v = sim.fleet.get(f"ramp.{i}")
        assert v is None or (v.hold_x_m is None and v.lane_changes is LaneChanges.DEFAULT)
    sim.add("ramp.9", "ramp", -650.0)
    sim.advance(ctl, 5.0)
    assert not [e for e in sim.log if e[1] == "hold" and e[2] == "ramp.9"]


def idle_comc(sim: FakeFacade, plan_main: float, plan_ramp: float, queued: int) -> CoMCController:
    ctl = CoMCController(plan_for(PARAMS, plan_main, plan_ramp), PARAMS, 3, CoMCSpec())
    ctl.start(sim)
    ctl.appointing = False
    for i in range(queued):
        sim.add(f"ramp.{i}", "ramp", -ctl.plan.wait_position_m - 20.0 - 30.0 * i)
    sim.advance(ctl, 60.0)
    return ctl


def test_a_swap_moves_wp_up_at_once_and_back_only_once_the_queue_is_empty() -> None:
    sim = FakeFacade()
    ctl = idle_comc(sim, 1800.0, 500.0, queued=2)  # S = 448 m
    small = plan_for(PARAMS, 1800.0, 300.0)  # S = 382 m
    swap_plan(ctl, sim, small, 1)
    assert ctl.plan == small and ctl.facilitation.plan == small and ctl.platoons.plan == small
    assert ctl.queue.place_x_m(0) == pytest.approx(-small.wait_position_m)
    large = plan_for(PARAMS, 1800.0, 500.0)
    swap_plan(ctl, sim, large, 2)
    assert ctl.queue.place_x_m(0) == pytest.approx(-small.wait_position_m)  # the queue keeps its places
    assert hand_back_queue(ctl, sim) == 2
    settle_wait_position(ctl)
    assert ctl.queue.place_x_m(0) == pytest.approx(-large.wait_position_m)


def test_a_swap_needs_an_idle_controller() -> None:
    sim = FakeFacade()
    ctl = idle_comc(sim, 1800.0, 500.0, queued=0)
    ctl._open.append(object())  # type: ignore[arg-type]
    with pytest.raises(RuntimeError, match="between cycles"):
        swap_plan(ctl, sim, plan_for(PARAMS, 1800.0, 300.0), 1)


def test_a_full_ramp_stays_in_cocms_queue() -> None:
    """No vehicle is hidden from CoMC: past the ramp's room it joins the queue (``queue_overflow``)."""
    sim = FakeFacade()
    ctl = idle_comc(sim, 1800.0, 500.0, queued=0)
    places = ramp_places(ctl, sim.geometry().ramp_m)
    # 700 m ramp - 50.5 m braking - 447.7 m to WP = 201.8 m, 7.87 m a place: 25, minus 2 kept free
    assert places == 23
    for k in range(places + 3):
        sim.add(f"ramp.{k}", "ramp", -690.0 + 0.1 * k)
        ctl.step(sim)
        sim._departed = []
    assert ctl.queue.vehicles == [f"ramp.{k}" for k in range(places + 3)]


def test_a_pending_swap_is_called_off_when_the_queue_nears_the_ramps_room() -> None:
    sim, ctl = FakeFacade(), adaptive(activation_z=0.75)
    counting(sim, 30, 8)
    ctl.start(sim)
    sim.advance(ctl, 250.0)
    assert ctl.comc is not None
    places = ramp_places(ctl.comc, sim.geometry().ramp_m)
    for i in range(places - 3):
        sim.add(f"ramp.{i}", "ramp", -ctl.comc.plan.wait_position_m - 5.0 - 8.5 * i)
    sim.advance(ctl, 0.1)
    assert len(ctl.comc.queue.vehicles) == places - 3
    ctl.pending = plan_for(PARAMS, 1800.0, 300.0)
    ctl.comc.appointing = False
    sim.advance(ctl, 0.1)
    assert ctl.pending is None and ctl.comc.appointing and ctl.swaps_cancelled == 1
    more = plan_for(PARAMS, 1800.0, 540.0)  # a plan for more ramp demand than the running 480 veh/h
    ctl.pending = more
    ctl.comc.appointing = False
    sim.advance(ctl, 0.1)
    assert ctl.comc.plan is more and ctl.pending is None and ctl.swaps_cancelled == 1  # swapped in, idle


def test_switching_on_after_a_shoulder_plans_for_the_present_demand_not_the_shoulders() -> None:
    """Peak seed 3: switched on with the shoulder's inputs (n = 4 for 298 veh/h), the queue overfilled."""
    sim, ctl = FakeFacade(), adaptive()
    counting(sim, 27, 5)  # 1620 + 300 veh/h: off, the inputs settle on the shoulder
    ctl.start(sim)
    sim.advance(ctl, 1200.0)
    assert ctl.mode is Mode.INACTIVE and ctl.inputs_vph == pytest.approx((1620.0, 300.0))
    counting(sim, 30, 8)  # 1800 + 480 veh/h
    while ctl.mode is Mode.INACTIVE:
        sim.advance(ctl, 60.0)
    row = ctl.tables()["plan_trace"].iloc[-1]
    assert ctl.comc is not None and row["mode"] == "active"
    assert ctl.inputs_vph == pytest.approx((row["main_est_vph"], row["ramp_est_vph"]))
    assert ctl.comc.plan.ramp_vph == pytest.approx(row["ramp_est_vph"]) and row["ramp_est_vph"] > 400.0


def test_at_the_default_caution_2c_switches_on_in_5_minutes_and_2a_or_a_high_1a_hour_do_not() -> None:
    """2C on at 300.5 s by the fast path; 2A and 1A's mainline 1.7 SE high never.

    The fast path: a 30 s benefit at 0.75 SE low on 300 s of counts; else the 900 s window at 1.5.
    """
    sim, ctl = FakeFacade(), adaptive()
    counting(sim, 30, 8)  # 1800 + 480 veh/h
    ctl.start(sim)
    sim.advance(ctl, 260.0)
    assert ctl.mode is Mode.INACTIVE  # at 240.5 s, 180 s of counts: the cautious benefit is -4.0 s
    sim.advance(ctl, 60.0)
    assert ctl.mode is Mode.ACTIVE  # at 300.5 s
    for main_per_min, ramp_per_min in ((29, 5), (30, 5)):  # 1740 + 300 veh/h; 2A, 1800 + 300 veh/h
        sim, ctl = FakeFacade(), adaptive()
        counting(sim, main_per_min, ramp_per_min)
        ctl.start(sim)
        sim.advance(ctl, 3600.0)
        assert ctl.mode is Mode.INACTIVE and ctl.comc is None


def warm(main_vph: float, ramp_vph: float) -> AdaptiveCoMCController:
    """The controller starting from a time-of-day table's flows (``[adaptive] warm_start``)."""
    spec = AdaptiveSpec(ramp_entry_count=False, warm_start=True)
    return AdaptiveCoMCController(PARAMS, 3, CoMCSpec(), spec, prior=Prior(main_vph, ramp_vph))


def test_a_warm_start_runs_comc_from_the_first_step_where_the_prior_demand_pays() -> None:
    sim, ctl = FakeFacade(), warm(1800.0, 480.0)
    counting(sim, 30, 8)  # the loops agree with the prior
    ctl.start(sim)
    assert ctl.mode is Mode.ACTIVE and ctl.comc is not None  # at 0 s, before any count
    assert ctl.comc.plan == plan_for(PARAMS, 1800.0, 480.0)
    sim.add("ramp.0", "ramp", -650.0)
    sim.advance(ctl, 1.0)
    assert "hold" in {e[1] for e in sim.log if e[2] == "ramp.0"}
    sim.advance(ctl, 900.0)
    assert ctl.mode is Mode.ACTIVE and ctl.switches == 1 and ctl.swaps == 0
    assert ctl.summary()["adaptive_active_s"] == pytest.approx(900.5)  # 0 s to the last decision
    trace = ctl.tables()["plan_trace"]  # the warm start's row, then a decision a minute from 180.5 s
    assert trace["t_s"].iloc[:2].tolist() == [0.0, 180.5] and trace["mode"].iloc[0] == "active"
    assert math.isnan(trace["main_est_vph"].iloc[0]) and trace["plan_ramp_vph"].iloc[0] == 480.0
    assert mode_at(trace, 100.0) == "active"  # an event before the first decision is CoMC's
    for main_vph, ramp_vph in ((1620.0, 300.0), (1800.0, 700.0)):  # 1A: CoMC costs; no feasible plan
        sim, ctl = FakeFacade(), warm(main_vph, ramp_vph)
        ctl.start(sim)
        assert ctl.mode is Mode.INACTIVE and ctl.comc is None and ctl.inputs_vph is None
        assert ctl.trace == [] and ctl.summary()["adaptive_active_s"] == 0.0


def test_a_warm_start_counts_its_time_on_in_a_run_shorter_than_the_first_decision() -> None:
    sim, ctl = FakeFacade(), warm(1800.0, 480.0)
    ctl.start(sim)
    sim.advance(ctl, 100.0)
    assert ctl.summary()["adaptive_active_s"] == pytest.approx(100.0, abs=0.11)  # to the last step


def test_after_a_warm_start_the_loops_decide_once_the_switch_dwell_has_passed() -> None:
    sim, ctl = FakeFacade(), warm(1800.0, 480.0)
    counting(sim, 26, 5)  # the day is lighter: 1560 + 300 veh/h
    ctl.start(sim)
    sim.advance(ctl, 290.0)
    assert ctl.mode is Mode.ACTIVE  # the benefit at the estimates is below 0 s, but 300 s must pass
    sim.advance(ctl, 70.0)
    assert ctl.mode is not Mode.ACTIVE and ctl.switches == 2  # at 300.5 s
    # a plan window after the warm start the prior's regime follows the counts (mainline), or a
    # change is detected in them and its new regime waits for a plan window of data (ramp)
    assert ctl.inputs_vph == pytest.approx((1560.0, 480.0))
    sim.advance(ctl, 180.0)
    assert ctl.inputs_vph == pytest.approx((1560.0, 300.0))  # at 480.5 s, the plan's dwell after 300.5 s


def test_the_ramp_is_counted_where_it_enters_so_a_queue_over_the_loop_cannot_blind_it() -> None:
    """2C seed 402: gated vehicles stood over the ramp loop, which read 48-264 veh/h; plans followed."""
    sim, ctl = FakeFacade(), adaptive(ramp_entry_count=True)
    counting(sim, 30, 0)  # the ramp loop counts nobody: a queue stands over it
    ctl.start(sim)
    for k in range(40):  # 8 ramp vehicles a minute enter (480 veh/h) over 300 s, from 60 s on
        sim.advance(ctl, 7.5 if k else 60.0)
        sim.add(f"ramp.{k}", "ramp", -695.0)
    sim.advance(ctl, 61.0)
    row = ctl.tables()["plan_trace"].iloc[-1]
    assert row["t_s"] == 360.5
    assert row["ramp_est_vph"] == pytest.approx(480.0)  # 40 in the 5 minutes [60, 360) s


def test_vehicles_that_cannot_enter_a_full_ramp_count_as_arrived_when_due() -> None:
    """Those SUMO cannot insert count when they are due.

    Peak seed 10: with the queue back to the ramp's entry, SUMO inserted what the queue let in
    (36-288 veh/h against 500 demanded) and the plan shrank to n = 1-4.
    """
    sim, ctl = FakeFacade(), adaptive(ramp_entry_count=True)
    counting(sim, 30, 0)
    ctl.start(sim)
    sim.advance(ctl, 60.0)
    for k in range(40):  # 480 veh/h due over [60, 360) s: 10 enter, 30 wait at the entry
        if k < 10:
            sim.add(f"ramp.{k}", "ramp", -695.0)
        else:
            sim.waiting["ramp"] = k - 9
        sim.advance(ctl, 7.5)
    sim.advance(ctl, 1.0)
    row = ctl.tables()["plan_trace"].iloc[-1]
    assert row["t_s"] == 360.5
    assert row["ramp_est_vph"] == pytest.approx(480.0)  # 10 entered + 30 more waiting in 5 minutes


def test_on_two_lanes_the_plan_is_the_merge_lanes_at_the_lanes_measured_shares() -> None:
    pays = BenefitMap((1000.0, 6000.0), (100.0, 900.0), ((50.0, 50.0), (50.0, 50.0)))
    ctrl = AdaptiveCoMCController(PARAMS, 3, CoMCSpec(), AdaptiveSpec(), benefit=pays, main_lanes=2)
    loops = [(loop.loop_id, loop.lane, loop.x_m) for loop in ctrl.needs.loops if loop.stream == "main"]
    assert loops == [(f"{MAIN_LOOP}_L0", 0, -1900.0), (f"{MAIN_LOOP}_L1", 1, -1900.0)]
    ctrl.lanes[0].add(Interval(300.0, 300.0, 150, 30.0))  # 1800 veh/h on the merge lane
    ctrl.lanes[1].add(Interval(300.0, 300.0, 100, 30.0))  # 1200 on lane 1
    plan = ctrl._solve(PARAMS, 3000.0, 500.0)
    expected = plan_lanes(PARAMS, [1800.0, 1200.0], 500.0, "tabulated")
    assert plan == expected.merge and ctrl._courtesy(plan) == expected.courtesy_vph > 0
    no_courtesy = CoMCSpec(courtesy=False)
    off = AdaptiveCoMCController(PARAMS, 3, no_courtesy, AdaptiveSpec(), benefit=pays, main_lanes=2)
    off.lanes[0].add(Interval(300.0, 300.0, 150, 30.0))
    off.lanes[1].add(Interval(300.0, 300.0, 100, 30.0))
    plan = off._solve(PARAMS, 3000.0, 500.0)
    assert plan == plan_for(PARAMS, 1800.0, 500.0) and off._courtesy(plan) == 0.0
