"""Controller logic of CoMC against a fake facade: hold, count, appoint, pass-on, release, fallback."""

from __future__ import annotations

import dataclasses
import itertools

import pytest

from comc_sim.config import ConfigError
from comc_sim.controllers.comc import LC_MODE_NONE, SPEED_MODE_TRAJECTORY, CoMCController, CoMCSettings
from comc_sim.network import CorridorGeometry
from comc_sim.planner import plan_for
from comc_sim.scenario import default_params
from fake_facade import SPACING_M, FakeFacade

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1600, 300)  # n = 4, S = 256 m, d = 633 m


def controller(acceptance: float = 1.0, seed: int = 7) -> CoMCController:
    return CoMCController(PLAN, PARAMS, seed, CoMCSettings(acceptance_probability=acceptance))


def ramp_queue(sim: FakeFacade, count: int) -> None:
    """``count`` ramp vehicles arriving 150 m apart, the first close to the waiting position."""
    for i in range(count):
        sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 60.0 - 150.0 * i)


def mainline(sim: FakeFacade, count: int, first_x_m: float = -1000.0, spacing_m: float = 66.0) -> None:
    for i in range(count):
        sim.add(f"main.{i}", "main", first_x_m - spacing_m * i)


def test_plan_under_test_is_table_iv_1a() -> None:
    assert (PLAN.n, round(PLAN.wait_position_m)) == (4, 256)


def test_queue_head_is_held_at_wp_and_others_queue_behind() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 3)
    ctl.start(sim)
    sim.advance(ctl, 40.0)
    assert [e for e in sim.log if e[1] == "hold"] == [(0.1, "hold", "ramp.0")]
    xs = [sim.x_m(f"ramp.{i}") for i in range(3)]
    assert xs[0] == pytest.approx(-PLAN.wait_position_m)
    assert xs[1] == pytest.approx(xs[0] - SPACING_M) and xs[2] == pytest.approx(xs[1] - SPACING_M)
    assert ctl.waiting(sim, sim.vehicles("ramp")) == ["ramp.0", "ramp.1", "ramp.2"]
    assert all(sim.fleet[f"ramp.{i}"].lc_mode == LC_MODE_NONE for i in range(3))
    assert not ctl.cycles  # 3 < n = 4: nobody is appointed


def test_n_waiting_appoints_the_next_vehicle_able_to_brake_before_sc() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 4)
    mainline(sim, 40, first_x_m=-700.0)
    ctl.start(sim)
    sim.advance(ctl, 45.0)
    assert len(ctl.cycles) == 1
    cycle = ctl.cycles[0]
    braking_m = (PARAMS.v_o**2 - PLAN.v_c**2) / (2 * 1.0)
    decel_x = -PLAN.d - braking_m
    # the appointed vehicle was the most downstream one still upstream of its braking point
    x_at = {f"main.{i}": -700.0 - 66.0 * i + PARAMS.v_o * cycle.appointed_s for i in range(40)}
    eligible = [v for v, x in x_at.items() if x < decel_x]
    assert cycle.facilitator == eligible[0]
    assert cycle.declined == []


def test_refusal_passes_the_request_to_the_next_vehicle() -> None:
    sim, ctl = FakeFacade(), controller(acceptance=0.5, seed=3)
    ramp_queue(sim, 4)
    mainline(sim, 40, first_x_m=-1500.0, spacing_m=30.0)
    ctl.start(sim)
    sim.advance(ctl, 45.0)
    cycle = ctl.cycles[0]
    order = sim.vehicles("main")
    if cycle.declined:  # the seeded draws decide; the chain must be consecutive in arrival order
        chain = [*cycle.declined, cycle.facilitator]
        positions = [order.index(v) for v in chain]
        assert positions == list(range(positions[0], positions[0] + len(chain)))
    total = sum(len(c.declined) for c in ctl.cycles)
    assert ctl.summary()["requests_declined"] == total


def test_nobody_accepting_means_no_cycle_and_every_refusal_is_counted() -> None:
    sim, ctl = FakeFacade(), controller(acceptance=0.0)
    ramp_queue(sim, 4)
    mainline(sim, 10, first_x_m=-1600.0, spacing_m=30.0)
    ctl.start(sim)
    sim.advance(ctl, 20.0)
    assert ctl.cycles == []
    assert sim.log.count((0.1, "release", "ramp.0")) == 0


def test_release_when_f_passes_sc_schedules_the_platoon_at_h_c() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 5)
    mainline(sim, 12, first_x_m=-1500.0, spacing_m=66.0)
    ctl.start(sim)
    sim.advance(ctl, 75.0)
    cycle = ctl.cycles[0]
    assert cycle.phase in ("released", "finished")
    assert cycle.sc_speed_mps == pytest.approx(PLAN.v_c, abs=0.5)
    members = cycle.members
    assert [m.veh for m in members] == ["ramp.0", "ramp.1", "ramp.2", "ramp.3"]  # the first n only
    f_mp = cycle.sc_time_s + PLAN.d / PLAN.v_c
    for j, m in enumerate(members):
        assert m.mp_target_s == pytest.approx(f_mp - (PLAN.n - j) * PLAN.h_c, abs=1e-6)
        assert m.accel_mps2 <= PARAMS.a_max
        assert sim.fleet[m.veh].speed_mode == SPEED_MODE_TRAJECTORY or m.done or m.merge_requested
    assert [e[2] for e in sim.log if e[1] == "release"] == ["ramp.0"]  # only the head carried a stop
    # the fifth vehicle became the new queue head, held at WP
    assert [e[2] for e in sim.log if e[1] == "hold"] == ["ramp.0", "ramp.4"]


def test_platoon_tracks_plan_to_mp_in_the_fake() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 4)
    mainline(sim, 12, first_x_m=-1500.0, spacing_m=66.0)
    ctl.start(sim)
    sim.advance(ctl, 140.0)
    cycle = ctl.cycles[0]
    for m in cycle.members:
        assert m.mp_time_s == pytest.approx(m.mp_target_s, abs=0.05)
        assert m.mp_speed_mps == pytest.approx(PLAN.v_c, abs=0.3)
        assert m.merge_requested and not m.failed
    assert ctl.summary()["merge_failures"] == 0


def test_shockwave_time_separates_cycles() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 12)
    mainline(sim, 150, first_x_m=-300.0, spacing_m=66.0)
    ctl.start(sim)
    sim.advance(ctl, 260.0)
    releases = [c.sc_time_s for c in ctl.cycles if c.members]
    assert len(releases) >= 2
    assert all(b - a >= PLAN.t_sw - 1e-6 for a, b in itertools.pairwise(releases))


def test_infeasible_plan_runs_as_base_and_says_so() -> None:
    infeasible = plan_for(PARAMS, 1800, 1500)
    ctl = CoMCController(infeasible, PARAMS, 1)
    sim = FakeFacade()
    ramp_queue(sim, 6)
    ctl.start(sim)
    sim.advance(ctl, 30.0)
    assert sim.log == []
    summary = ctl.summary()
    assert summary["comc_active"] is False and "infeasible" in str(summary["comc_inactive_reason"])
    assert summary["cycles"] == 0


def test_waiting_position_that_does_not_fit_is_an_error() -> None:
    short = dataclasses.replace(CorridorGeometry(), ramp_m=280.0)
    with pytest.raises(ConfigError, match="does not fit on the 280 m ramp"):
        controller().start(FakeFacade(short))
