"""Adaptive CoMC's switch-on: the ramp vehicles nobody drove then hold back its first facilitator."""

from __future__ import annotations

from comc_sim.controllers.adaptive.inherited import InheritedRamp
from fake_facade import FakeFacade


def test_no_facilitator_until_the_inherited_ramp_vehicles_have_merged() -> None:
    sim = FakeFacade()
    sim.add("ramp.1", "ramp", 200.0, 2.0)  # standing near the acceleration lane's end
    sim.add("ramp.2", "ramp", -150.0)  # on the ramp, not yet at the acceleration lane
    sim.add("ramp.3", "ramp", -400.0)  # CoMC's: queued
    sim.add("ramp.0", "ramp", 300.0)  # merged before the switch-on: not inherited
    sim.fleet["ramp.0"].lane = 1
    inherited = InheritedRamp()
    inherited.seize(sim, lambda veh: veh == "ramp.3")
    assert inherited.vehicles == {"ramp.1", "ramp.2"} and inherited.inherited == 2
    assert inherited.gate(sim, True) is False and inherited.waits == 1
    assert inherited.gate(sim, False) is False and inherited.waits == 1  # CoMC not appointing: no wait
    sim.fleet["ramp.1"].lane = 1  # merged
    sim.fleet["ramp.2"].x_m = 100.0  # on the acceleration lane now
    assert inherited.gate(sim, True) is False and inherited.vehicles == {"ramp.2"}
    del sim.fleet["ramp.2"]  # left (teleported)
    assert inherited.gate(sim, True) is True and not inherited.vehicles
    assert inherited.summary() == {"adaptive_inherited": 2, "adaptive_inherited_waits": 2}
