"""Anticipated appointment against the fake facade: predicted standing, the choice of F, the fallback."""

from __future__ import annotations

import math

import pytest

from comc_sim.controllers.comc import CoMCController
from comc_sim.controllers.comc.anticipation import (
    READY_MARGIN_S,
    STOP_APPROACH_DECEL_MPS2,
    stand_time_s,
)
from comc_sim.controllers.comc.queue import RampQueue, place_spacing_m
from comc_sim.controllers.comc.release import min_planned_gap_m
from comc_sim.controllers.comc.state import Counters, CyclePhase
from comc_sim.corridor.scenario import CoMCSpec
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for
from fake_facade import FakeFacade

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1600, 300)  # 1A: n = 4, S = 256 m
SPACING_M = place_spacing_m(PARAMS.length, PARAMS.cc0)


def controller(extra: int = 10, anticipate: bool = True, hold: bool = True) -> CoMCController:
    spec = CoMCSpec(extra_members=extra, anticipate=anticipate, hold_formed_queue=hold)
    return CoMCController(PLAN, PARAMS, 7, spec)


def test_the_queue_predicts_each_standing_time_until_the_first_without_its_place() -> None:
    sim = FakeFacade()
    queue = RampQueue(-PLAN.wait_position_m, SPACING_M, Counters())
    sim.add("ramp.0", "ramp", -PLAN.wait_position_m)  # at WP already
    sim.add("ramp.1", "ramp", -500.0)
    sim.add("ramp.2", "ramp", -650.0)
    for veh in ("ramp.0", "ramp.1", "ramp.2"):
        queue.register(sim, veh, math.inf)
    sim.fleet["ramp.0"].speed_mps = 0.0
    v_r = PARAMS.v_r
    times = queue.stand_times(sim, 10.0, v_r, PARAMS.a_max, STOP_APPROACH_DECEL_MPS2)
    expected = [
        10.0,
        stand_time_s(10.0, -500.0, v_r, queue.place_x_m(1), v_r, PARAMS.a_max, STOP_APPROACH_DECEL_MPS2),
        stand_time_s(10.0, -650.0, v_r, queue.place_x_m(2), v_r, PARAMS.a_max, STOP_APPROACH_DECEL_MPS2),
    ]
    assert times == pytest.approx(expected)
    # the n-th (here the third) stands at the latest of them: the platoon is complete then
    assert max(times) == pytest.approx(expected[2])
    queue._target.pop("ramp.1")  # as after a refused stop: nothing behind it is predictable
    assert queue.stand_times(sim, 10.0, v_r, PARAMS.a_max, STOP_APPROACH_DECEL_MPS2) == [10.0]


def test_f_is_appointed_before_the_nth_stands_and_reaches_sc_after_it() -> None:
    sim, ctl = FakeFacade(), controller()
    for i in range(3):  # three standing soon, the fourth 500 m behind
        sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 20.0 - 10.0 * i)
    sim.add("ramp.3", "ramp", -650.0)
    sim.add_mainline(40, -700.0)
    ctl.start(sim)
    fourth_stood = math.nan
    while sim.now_s < 120.0 and not ctl.cycles:
        sim.advance(ctl, 0.1)
    assert ctl.cycles, "an F was appointed"
    cycle = ctl.cycles[0]
    assert cycle.anticipated and cycle.waiting_at_appointment < PLAN.n  # before the n-th stood
    while sim.now_s < 200.0 and cycle.phase is not CyclePhase.RELEASED:
        sim.advance(ctl, 0.1)
        if math.isnan(fourth_stood) and sim.is_stopped("ramp.3"):
            fourth_stood = sim.now_s
    assert cycle.phase is CyclePhase.RELEASED
    assert cycle.predicted_sc_s >= cycle.predicted_formed_s + READY_MARGIN_S - 1e-9
    # the fake takes v_C at once instead of braking linearly: F is a little later than predicted
    assert cycle.predicted_sc_s - 0.2 <= cycle.sc_time_s <= cycle.predicted_sc_s + 2.0
    assert fourth_stood <= cycle.sc_time_s  # the fake drives to its stop quicker than predicted
    assert [m.veh for m in cycle.members] == [f"ramp.{i}" for i in range(4)]
    assert ctl.summary()["anticipation_short"] == 0
    assert ctl.summary()["anticipated_cycles"] == 1


def test_among_candidates_the_gap_that_admits_the_whole_platoon_is_preferred() -> None:
    # Six stand (n = 4 plus two a wide gap may take). "early" follows main.lead by 2.5 s: its gap
    # admits n but not six; "wide" has 4.65 s ahead of it and admits all six (eq. 23 with 4.65 s
    # instead of h_O). Passing SC within CHOICE_WINDOW_S after "early", "wide" is preferred; 7 s
    # after (outside the window), "early" is taken.
    for name, gap_ahead_m, expected in (("outside", 233.0, "early"), ("inside", 155.0, "wide")):
        sim, ctl = FakeFacade(), controller()
        for i in range(6):
            sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 10.0 - 10.0 * i)
        ctl.start(sim)
        sim.advance(ctl, 25.0)
        assert ctl.queue.waiting(sim) == 6
        sim.add("main.lead", "main", -800.0)  # past its braking point: not a candidate
        sim.add("early", "main", -800.0 - 83.3)  # 2.5 s behind main.lead
        sim.add("wide", "main", -800.0 - 83.3 - gap_ahead_m)
        sim.add("tail", "main", -800.0 - 83.3 - gap_ahead_m - 300.0)
        sim.advance(ctl, 40.0)
        assert ctl.cycles, name
        assert ctl.cycles[0].facilitator == expected, name
        assert ctl.cycles[0].anticipated


def test_an_unpredictable_queue_falls_back_to_the_count_rule_and_is_counted() -> None:
    # Eight stand; the first four are released; the other four move up to WP and places 1-3.
    # With no earlier moves up to learn from, a move up is unpredictable: the platoon's completion
    # is only known once it has happened, and F is chosen then, as by today's rule (counted).
    sim, ctl = FakeFacade(), controller(extra=0, hold=False)
    for i in range(8):
        sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 10.0 - 10.0 * i)
    sim.add_mainline(120, -400.0)
    ctl.start(sim)
    sim.advance(ctl, 200.0)
    assert len(ctl.cycles) >= 2
    first, second = ctl.cycles[0], ctl.cycles[1]
    assert first.anticipated
    assert {e[2] for e in sim.log if e[1] == "move_hold"} >= {f"ramp.{i}" for i in range(4, 8)}
    assert not second.anticipated and second.waiting_at_appointment >= PLAN.n
    assert ctl.summary()["anticipation_fallbacks"] >= 1
    assert [m.veh for m in second.members] == [f"ramp.{i}" for i in range(4, 8)]


def test_without_anticipation_nobody_is_appointed_before_n_stand() -> None:
    sim, ctl = FakeFacade(), controller(anticipate=False)
    for i in range(3):
        sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 20.0 - 10.0 * i)
    sim.add("ramp.3", "ramp", -650.0)
    sim.add_mainline(40, -700.0)
    ctl.start(sim)
    sim.advance(ctl, 120.0)
    assert ctl.cycles and all(not c.anticipated for c in ctl.cycles)
    assert ctl.cycles[0].waiting_at_appointment >= PLAN.n
    assert ctl.summary()["anticipation_fallbacks"] == 0


def test_a_formed_queue_is_released_from_where_it_stands() -> None:
    sim, ctl = FakeFacade(), controller(extra=0)
    for i in range(9):
        sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 10.0 - 10.0 * i)
    sim.add_mainline(120, -400.0)
    ctl.start(sim)
    sim.advance(ctl, 200.0)
    first, second = ctl.cycles[0], ctl.cycles[1]
    assert [m.veh for m in first.members] == [f"ramp.{i}" for i in range(4)]
    # five were left, at least n: nobody moved up; the next four started from their places 4-7
    assert not [e for e in sim.log if e[1] == "move_hold" and e[2] in {f"ramp.{i}" for i in range(4, 8)}]
    assert [m.veh for m in second.members] == [f"ramp.{i}" for i in range(4, 8)]
    assert [m.x0_m for m in second.members] == pytest.approx([ctl.place_x_m(k) for k in range(4, 8)])
    assert all(m.accel_mps2 <= PARAMS.a_max for m in second.members)
    assert min_planned_gap_m(second.members, PLAN.v_c_mps, PARAMS.length, 0.05) >= PARAMS.cc0
    assert ctl.summary()["guard_interventions"] == 0
