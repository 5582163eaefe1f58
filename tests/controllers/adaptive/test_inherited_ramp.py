"""Adaptive CoMC's switch-on: the ramp vehicles nobody drove then hold back its first facilitator."""

from __future__ import annotations

from comc_sim.controllers.adaptive.inherited import InheritedRamp
from fake_facade import FakeFacade


def nobody(veh: str) -> bool:
    """CoMC owns no vehicle."""
    return False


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
    assert inherited.gate(sim, True, nobody) is False and inherited.waits == 1
    assert inherited.gate(sim, False, nobody) is False and inherited.waits == 1  # not appointing: no wait
    sim.fleet["ramp.1"].lane = 1  # merged
    sim.fleet["ramp.2"].x_m = 100.0  # on the acceleration lane now
    assert inherited.gate(sim, True, nobody) is False and inherited.vehicles == {"ramp.2"}
    del sim.fleet["ramp.2"]  # left (teleported)
    assert inherited.gate(sim, True, nobody) is True and not inherited.vehicles
    assert inherited.summary() == {"adaptive_inherited": 2, "adaptive_inherited_waits": 2}


def test_a_vehicle_comc_queues_after_the_switch_on_is_no_longer_inherited() -> None:
    # entered in the switch-on's step, before CoMC's queue registered it: held at CoMC's own waiting
    # position, it would never merge, and the gate would never open
    sim = FakeFacade()
    sim.add("ramp.1", "ramp", -695.0)
    inherited = InheritedRamp()
    inherited.seize(sim, nobody)
    assert inherited.vehicles == {"ramp.1"}
    queued = {"ramp.1"}
    assert inherited.gate(sim, True, queued.__contains__) is True and not inherited.vehicles
