"""CoMC shows its roles through the facade (coloured in sumo-gui): held, F, platoon members."""

from __future__ import annotations

from comc_sim.controllers.base import Role
from comc_sim.controllers.comc import CoMCController
from comc_sim.corridor.scenario import CoMCSpec
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for
from fake_facade import FakeFacade

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1600, 300)  # n = 4


def test_held_vehicles_f_and_members_are_marked() -> None:
    sim = FakeFacade()
    ctl = CoMCController(PLAN, PARAMS, 7, CoMCSpec())
    for i in range(5):
        sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 60.0 - 150.0 * i)
    sim.add_mainline(30, -1500.0)
    ctl.start(sim)
    sim.advance(ctl, 100.0)
    cycle = ctl.cycles[0]
    members = [m.veh for m in cycle.members]
    assert members == ["ramp.0", "ramp.1", "ramp.2", "ramp.3"]
    assert sim.roles[cycle.facilitator] is Role.FACILITATOR
    assert all(sim.roles[veh] is Role.MEMBER for veh in members)
    assert sim.roles["ramp.4"] is Role.HELD
    assert not any(veh.startswith("main.") for veh in sim.roles if veh != cycle.facilitator)
