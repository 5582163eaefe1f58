"""Steps 1-2 of CoMC: the ramp queue against the fake facade."""

from __future__ import annotations

import math

import pytest

from comc_sim.controllers.base import LaneChanges
from comc_sim.controllers.comc.queue import RampQueue, place_spacing_m
from comc_sim.controllers.comc.state import Counters
from fake_facade import FakeFacade

WP_M = -250.0
SPACING_M = place_spacing_m(4.37, 1.5)


class QueueStepper:
    """Calls the queue's tasks the way the controller does: register each step, tidy twice a second."""

    def __init__(self, queue: RampQueue, frozen: bool = False) -> None:
        self.queue, self.frozen, self.calls = queue, frozen, 0

    def step(self, sim: FakeFacade) -> None:
        for veh in sim.departed():
            self.queue.register(sim, veh, math.inf)
        if self.calls % 5 == 0:
            self.queue.tidy(sim, math.inf, self.frozen)
        self.calls += 1


@pytest.fixture
def queue() -> RampQueue:
    return RampQueue(WP_M, SPACING_M, Counters())


def test_places_are_wp_then_one_spacing_behind_each(queue: RampQueue) -> None:
    assert [queue.place_x_m(k) for k in range(3)] == pytest.approx(
        [WP_M, WP_M - SPACING_M, WP_M - 2 * SPACING_M]
    )


def test_arrivals_stand_at_their_places_and_count_as_waiting(queue: RampQueue) -> None:
    sim = FakeFacade()
    for i in range(3):
        sim.add(f"ramp.{i}", "ramp", WP_M - 60.0 - 150.0 * i)
    sim.advance(QueueStepper(queue), 60.0)
    assert queue.waiting(sim) == 3
    for k in range(3):
        assert sim.x_m(f"ramp.{k}") == pytest.approx(queue.place_x_m(k))
        assert sim.fleet[f"ramp.{k}"].lane_changes is LaneChanges.NONE


def test_the_queue_moves_up_after_a_release_but_not_while_frozen(queue: RampQueue) -> None:
    sim = FakeFacade()
    for i in range(3):
        sim.add(f"ramp.{i}", "ramp", WP_M - 60.0 - 150.0 * i)
    stepper = QueueStepper(queue)
    sim.advance(stepper, 60.0)
    assert queue.pop_front(1) == ["ramp.0"]
    del sim.fleet["ramp.0"]
    stepper.frozen = True
    sim.advance(stepper, 10.0)
    assert sim.x_m("ramp.1") == pytest.approx(WP_M - SPACING_M)  # frozen: nobody moves up
    assert queue.waiting(sim) == 0  # the head does not stand at WP
    stepper.frozen = False
    sim.advance(stepper, 20.0)
    assert sim.x_m("ramp.1") == pytest.approx(WP_M) and sim.x_m("ramp.2") == pytest.approx(WP_M - SPACING_M)
    assert queue.waiting(sim) == 2
