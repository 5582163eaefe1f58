"""F handed back by the chain guard: W99's safe speed with braking unlimited, v_C its cap, until EM."""

from __future__ import annotations

from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.comc import CoMCController
from comc_sim.controllers.comc.state import Cycle, CyclePhase, FacilitatorState
from comc_sim.corridor.scenario import load_scenario
from fake_facade import FakeFacade


def chained_f(sim: FakeFacade, leader_gap_m: float, leader_mps: float) -> tuple[CoMCController, Cycle]:
    """A released cycle of the 2C plan without members: F (main.f) chained at v_C 100 m past MP."""
    ctl = CONTROLLERS["comc-oracle"](load_scenario("2C"), 1)
    assert isinstance(ctl, CoMCController)
    v_c = ctl.plan.v_c_mps
    sim.add("main.f", "main", 100.0, v_c)
    sim.add("main.l", "main", 100.0 + leader_gap_m + 4.37, leader_mps)
    cycle = Cycle(index=0, appointed_s=0.0, facilitator="main.f", declined=[], waiting_at_appointment=0)
    cycle.phase = CyclePhase.RELEASED
    cycle.facilitator_state = FacilitatorState.CHAINED
    cycle.f_em_s = 1e9
    sim.set_speed("main.f", v_c)
    sim.set_safe_speed("main.f", False)
    return ctl, cycle


def test_the_chain_guard_gives_f_its_safe_speed_with_braking_unlimited_and_at_em_its_own_driving() -> None:
    sim = FakeFacade()
    ctl, cycle = chained_f(sim, 50.0, 14.0)  # 9 m/s slower, 50 m ahead: the guard intervenes
    ctl.platoons.guard_chain(sim, cycle, slow=True)
    f = sim.fleet["main.f"]
    assert cycle.facilitator_state is FacilitatorState.SAFE
    assert f.safe_speed and f.capped and f.command_mps == ctl.plan.v_c_mps  # v_C only a cap now
    cycle.f_em_s = 0.0
    ctl.facilitation.watch_mainline(sim, 1.0, 0.1, cycle)
    assert cycle.facilitator_state is FacilitatorState.DONE
    assert f.command_mps is None and f.safe_speed and not f.capped  # SUMO's own driving, mode 31


def test_a_leader_far_enough_ahead_leaves_f_chained() -> None:
    sim = FakeFacade()
    ctl, cycle = chained_f(sim, 400.0, 30.0)
    ctl.platoons.guard_chain(sim, cycle, slow=True)
    assert cycle.facilitator_state is FacilitatorState.CHAINED
    assert not sim.fleet["main.f"].safe_speed and not sim.fleet["main.f"].capped
