"""A queued ramp vehicle that leaves the network mid-run, on the real SUMO (the facade's ``left``).

SUMO reports a vehicle removed through TraCI among the arrived ones in the same step, as it does
a vehicle it teleports and that then arrives: the controller must drop it, not ask SUMO about it
(before, ``Vehicle 'ramp.371' is not known`` ended adaptive 2C, seed 3).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import libsumo
import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.base import NO_NEEDS, Facade, LaneChanges
from comc_sim.controllers.comc import CoMCController
from comc_sim.corridor.demand import Arrival
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.loops import LANE_CHANGE_MODES, SPEED_MODE_SAFE
from comc_sim.sim.runner import simulate

pytestmark = pytest.mark.integration


class RemovesOneQueued:
    """The CoMC controller, with the second queued ramp vehicle removed from SUMO once three wait."""

    def __init__(self, inner: CoMCController) -> None:
        self.inner = inner
        self.removed = ""
        self.decision_period_s = inner.decision_period_s
        self.needs = inner.needs

    def start(self, sim: Facade) -> None:
        self.inner.start(sim)

    def step(self, sim: Facade) -> None:
        if not self.removed and self.inner.queue.waiting(sim) >= 3:
            self.removed = self.inner.queue.vehicles[1]
            libsumo.vehicle.remove(self.removed)
        self.inner.step(sim)

    def tables(self) -> dict[str, object]:
        return self.inner.tables()  # type: ignore[return-value]

    def summary(self) -> dict[str, object]:
        return self.inner.summary()


def test_a_queued_vehicle_that_leaves_is_dropped_and_counted(tmp_path: Path) -> None:
    sc = load_scenario("2C").with_duration(400.0)
    inner = CONTROLLERS["comc-oracle"](sc, 1)
    assert isinstance(inner, CoMCController)
    ctl = RemovesOneQueued(inner)
    summary = simulate(sc, ctl, 1, tmp_path)  # type: ignore[arg-type]
    assert ctl.removed
    assert ctl.removed not in inner.queue.vehicles
    assert all(ctl.removed not in [m.veh for m in c.members] for c in inner.cycles)
    assert summary["vehicles_lost"] == 1
    assert summary["cycles"] >= 2  # the controller went on serving the queue
    assert summary["collisions"] == 0 and summary["emergency_brakes"] == 0



class StopsOneCommanded:
    """Commands a lone mainline vehicle as CoMC does a member (no lane changes, no safe speed), then to 0 m/s.

    Standing on the through lane, SUMO teleports it after ``time_to_teleport_s``; the modes it has
    right after are recorded.
    """

    decision_period_s = 0.1
    needs = NO_NEEDS

    def __init__(self, from_x_m: float = -1500.0) -> None:
        self.from_x_m = from_x_m
        """Where (m from MP) it is stopped: on the last edge, SUMO teleports it beyond its arrival edge."""
        self.modes: tuple[int, int] | None = None

    def start(self, sim: Facade) -> None:
        """Nothing to set up."""

    def step(self, sim: Facade) -> None:
        if "main.0" in sim.left() and self.modes is None:
            if "main.0" not in libsumo.vehicle.getIDList() + libsumo.vehicle.getTeleportingIDList():
                self.modes = (-1, -1)  # arrived with its teleport: gone
                return
            self.modes = libsumo.vehicle.getSpeedMode("main.0"), libsumo.vehicle.getLaneChangeMode("main.0")
        elif self.modes is None and sim.vehicles("main") == ["main.0"] and sim.x_m("main.0") > self.from_x_m:
            sim.set_lane_changes("main.0", LaneChanges.NONE)
            sim.set_safe_speed("main.0", False)
            sim.set_speed("main.0", 0.0)

    def tables(self) -> dict[str, object]:
        return {}

    def summary(self) -> dict[str, object]:
        return {}


def test_a_vehicle_sumo_teleports_is_given_back_to_sumos_driving(tmp_path: Path) -> None:
    sc = load_scenario("1A").with_duration(120.0)
    sc = dataclasses.replace(sc, sumo=dataclasses.replace(sc.sumo, time_to_teleport_s=10.0))
    ctl = StopsOneCommanded()
    summary = simulate(sc, ctl, 1, tmp_path, arrivals=[Arrival("main.0", "main", 0.0)])  # type: ignore[arg-type]
    assert summary["teleports"] == 1
    assert ctl.modes == (SPEED_MODE_SAFE, LANE_CHANGE_MODES[LaneChanges.DEFAULT])
    assert summary["vehicles_completed"] == 1  # it reappeared further on and drove to the end


def test_a_vehicle_teleported_beyond_its_arrival_edge_needs_no_hand_back(tmp_path: Path) -> None:
    """Stopped on the last edge, it arrives with its teleport, in the same step: SUMO no longer knows it.

    Before, the hand-back asked SUMO about it and ended the run (`Vehicle 'ramp.871' is not known`,
    base runs of the peak, where a 60 s decision step ends with such a teleport).
    """
    sc = load_scenario("1A").with_duration(200.0)
    sc = dataclasses.replace(sc, sumo=dataclasses.replace(sc.sumo, time_to_teleport_s=10.0))
    ctl = StopsOneCommanded(from_x_m=sc.network.acc_lane_m + 100.0)
    summary = simulate(sc, ctl, 1, tmp_path, arrivals=[Arrival("main.0", "main", 0.0)])  # type: ignore[arg-type]
    assert summary["teleports"] == 1 and ctl.modes == (-1, -1)
