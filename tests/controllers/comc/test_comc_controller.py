"""The whole CoMC controller against a fake facade: hold, count, appoint, pass-on, release, fallback."""

from __future__ import annotations

import dataclasses
import itertools

import pytest

from comc_sim.config import ConfigError
from comc_sim.controllers.base import LaneChanges
from comc_sim.controllers.comc import CoMCController
from comc_sim.controllers.comc.queue import place_spacing_m
from comc_sim.controllers.comc.release import min_planned_gap_m, plan_members
from comc_sim.controllers.comc.state import CyclePhase, MemberPhase
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.corridor.scenario import CoMCSpec
from comc_sim.planner.inputs import default_params, load_paper
from comc_sim.planner.model import plan_for
from fake_facade import FakeFacade

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1600, 300)  # n = 4, S = 256 m, d = 633 m


def controller(acceptance: float = 1.0, seed: int = 7, extra: int = 10) -> CoMCController:
    return CoMCController(
        PLAN, PARAMS, seed, CoMCSpec(acceptance_probability=acceptance, extra_members=extra)
    )


def ramp_queue(sim: FakeFacade, count: int) -> None:
    """``count`` ramp vehicles arriving 150 m apart, the first close to the waiting position."""
    for i in range(count):
        sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 60.0 - 150.0 * i)


def test_plan_under_test_is_table_iv_1a() -> None:
    assert (PLAN.n, round(PLAN.wait_position_m)) == (4, 256)


def test_each_arrival_stops_at_its_queue_place_behind_wp() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 3)
    ctl.start(sim)
    sim.advance(ctl, 60.0)
    assert [e[2] for e in sim.log if e[1] == "hold"] == ["ramp.0", "ramp.1", "ramp.2"]
    spacing = place_spacing_m(PARAMS.length, PARAMS.cc0)
    for k in range(3):
        assert sim.x_m(f"ramp.{k}") == pytest.approx(-PLAN.wait_position_m - k * spacing)
        assert sim.fleet[f"ramp.{k}"].lane_changes is LaneChanges.NONE
    assert ctl.queue.waiting(sim) == 3
    assert not ctl.cycles  # 3 < n = 4: nobody is appointed


def test_n_waiting_appoints_the_next_vehicle_able_to_brake_before_sc() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 4)
    sim.add_mainline(40, first_x_m=-700.0)
    ctl.start(sim)
    sim.advance(ctl, 60.0)
    assert len(ctl.cycles) == 1
    cycle = ctl.cycles[0]
    decel_x = ctl.facilitation.decel_x_m
    # the appointed vehicle was the most downstream one still upstream of its braking point
    x_at = {f"main.{i}": -700.0 - 80.0 * i + PARAMS.v_o * cycle.appointed_s for i in range(40)}
    eligible = [v for v, x in x_at.items() if x < decel_x]
    assert cycle.facilitator == eligible[0]
    assert cycle.declined == []


def test_refusal_passes_the_request_to_the_next_vehicle() -> None:
    chains: list[list[str]] = []
    for seed in range(6):
        sim, ctl = FakeFacade(), controller(acceptance=0.5, seed=seed)
        ramp_queue(sim, 4)
        sim.add_mainline(60, first_x_m=-1500.0, spacing_m=80.0)
        ctl.start(sim)
        sim.advance(ctl, 60.0)
        ours = [[*c.declined, c.facilitator] for c in ctl.cycles]
        assert ctl.summary()["requests_declined"] == sum(len(c) - 1 for c in ours)
        chains += ours
    assert len(chains) == 6
    assert any(len(chain) > 1 for chain in chains), "with p = 0.5, six draws should include a refusal"
    for chain in chains:  # each refusal passed the request to the very next vehicle
        numbers = [int(v.split(".")[1]) for v in chain]
        assert numbers == list(range(numbers[0], numbers[0] + len(chain)))


def test_a_vehicle_with_too_short_a_gap_ahead_is_passed_over() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 4)
    # 60 m at 120 km/h is 1.8 s, under 1A's h_O = 2.25 s (with 80 m, the test above, one is appointed)
    sim.add_mainline(40, first_x_m=-700.0, spacing_m=60.0)
    ctl.start(sim)
    sim.advance(ctl, 45.0)
    assert ctl.queue.waiting(sim) >= PLAN.n
    assert ctl.cycles == []


def test_nobody_accepting_means_no_cycle() -> None:
    sim, ctl = FakeFacade(), controller(acceptance=0.0)
    ramp_queue(sim, 4)
    sim.add_mainline(10, first_x_m=-1600.0, spacing_m=80.0)
    ctl.start(sim)
    sim.advance(ctl, 60.0)
    assert ctl.cycles == []
    assert [e for e in sim.log if e[1] == "release"] == []


def test_release_when_f_passes_sc_schedules_the_platoon_at_h_c() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 5)
    sim.add_mainline(30, first_x_m=-1500.0, spacing_m=80.0)
    ctl.start(sim)
    sim.advance(ctl, 100.0)
    cycle = ctl.cycles[0]
    assert cycle.phase in (CyclePhase.RELEASED, CyclePhase.FINISHED)
    assert cycle.sc_speed_mps == pytest.approx(PLAN.v_c_mps, abs=0.1)
    members = cycle.members
    assert [m.veh for m in members] == ["ramp.0", "ramp.1", "ramp.2", "ramp.3"]  # the first n only
    f_mp = cycle.sc_time_s + PLAN.d_m / PLAN.v_c_mps
    for j, m in enumerate(members):
        assert m.mp_target_s == pytest.approx(f_mp - (PLAN.n - j) * PLAN.h_c_s, abs=1e-9)
        assert m.accel_mps2 <= PARAMS.a_max
    # eq. (16) for the leader, up to the correction for SUMO's step-wise position update (< 1 %)
    assert members[0].accel_mps2 == pytest.approx(PLAN.a_mps2, rel=0.01)
    assert [e[2] for e in sim.log if e[1] == "release"] == [m.veh for m in members]
    # the queue moved up: after the release only ramp.4's stop moved, forward, and it ends at WP
    moved = [e for e in sim.log if e[1] == "move_hold" and e[0] >= cycle.sc_time_s]
    assert {e[2] for e in moved} == {"ramp.4"}
    assert sim.fleet["ramp.4"].hold_x_m == pytest.approx(-PLAN.wait_position_m)


def test_platoon_follows_the_plan_to_mp_and_merges() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 4)
    sim.add_mainline(30, first_x_m=-1500.0, spacing_m=80.0)
    ctl.start(sim)
    sim.advance(ctl, 160.0)
    cycle = ctl.cycles[0]
    for m in cycle.members:
        assert m.mp_time_s == pytest.approx(m.mp_target_s, abs=0.05)
        assert m.mp_speed_mps == pytest.approx(PLAN.v_c_mps, abs=0.3)
        assert m.merge_requested and m.phase is MemberPhase.DONE
        assert sim.fleet.get(m.veh) is None or sim.fleet[m.veh].safe_speed
    summary = ctl.summary()
    assert summary["merge_failures"] == 0 and summary["guard_interventions"] == 0
    assert summary["arrival_error_s"] < 0.05


def test_shockwave_time_separates_cycles() -> None:
    sim, ctl = FakeFacade(), controller()
    ramp_queue(sim, 12)
    sim.add_mainline(150, first_x_m=-300.0, spacing_m=80.0)
    ctl.start(sim)
    sim.advance(ctl, 260.0)
    releases = [c.sc_time_s for c in ctl.cycles if c.members]
    assert len(releases) >= 2
    assert all(b - a >= PLAN.t_sw_s - 1e-6 for a, b in itertools.pairwise(releases))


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


@pytest.mark.parametrize("row", load_paper().table4, ids=lambda r: r.name)
def test_planned_platoon_trajectories_never_close_in(row: object) -> None:
    """Safety by design: from their queue places, consecutive members never come closer than CC0."""
    demand = row.demand  # type: ignore[attr-defined]
    plan = plan_for(PARAMS, demand.main_vph, demand.ramp_vph)
    ctl = CoMCController(plan, PARAMS, 1)
    xs = [ctl.place_x_m(j) for j in range(plan.n)]
    t_sc = 100.0
    members = plan_members(
        [f"m{j}" for j in range(plan.n)], xs, t_sc + plan.d_m / plan.v_c_mps, t_sc, 0.1, plan
    )
    assert members[0].start_s == pytest.approx(t_sc, abs=1e-6)  # eq. (16): the leader starts at SC
    assert min_planned_gap_m(members, plan.v_c_mps, PARAMS.length, 0.05) >= PARAMS.cc0


def wide_gap_cycle(extra: int) -> tuple[FakeFacade, CoMCController]:
    """Eight ramp vehicles waiting and one mainline vehicle ahead of F by far more than h_O."""
    sim, ctl = FakeFacade(), controller(extra=extra)
    for i in range(8):
        sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 10.0 - 20.0 * i)
    ctl.start(sim)
    sim.advance(ctl, 30.0)  # all eight stand in the queue
    sim.add("main.lead", "main", -800.0)  # past the point where F must begin to brake
    sim.add_mainline(20, first_x_m=-1400.0, spacing_m=80.0)  # main.lead is 600 m = 18 s ahead of them
    sim.advance(ctl, 110.0)
    return sim, ctl


def test_a_wide_gap_takes_more_than_n_members_when_more_wait() -> None:
    _, ctl = wide_gap_cycle(extra=10)
    cycle = ctl.cycles[0]
    assert cycle.facilitator == "main.0"
    members = cycle.members
    assert PLAN.n < len(members) <= 8
    assert [m.veh for m in members] == [f"ramp.{j}" for j in range(len(members))]
    f_mp = cycle.sc_time_s + PLAN.d_m / PLAN.v_c_mps
    for j, m in enumerate(members):
        assert m.mp_target_s == pytest.approx(f_mp - (len(members) - j) * PLAN.h_c_s, abs=1e-9)
        assert m.accel_mps2 <= PARAMS.a_max
        assert m.start_s >= cycle.sc_time_s - 1e-9  # nobody starts before the release
        assert m.mp_time_s == pytest.approx(m.mp_target_s, abs=0.1)
        assert m.mp_speed_mps == pytest.approx(PLAN.v_c_mps, abs=0.3)
    assert min_planned_gap_m(members, PLAN.v_c_mps, PARAMS.length, 0.05) >= PARAMS.cc0
    assert ctl.summary()["guard_interventions"] == 0


def test_extra_members_zero_keeps_the_papers_n() -> None:
    _, ctl = wide_gap_cycle(extra=0)
    assert len(ctl.cycles[0].members) == PLAN.n
