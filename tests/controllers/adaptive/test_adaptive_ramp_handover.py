"""The ramp's service: adaptive CoMC hands the ramp to its off mode when a platoon's worth waits to enter."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any, cast

from comc_sim.controllers.adaptive import AdaptiveCoMCController
from comc_sim.controllers.adaptive.controller import MAIN_LOOP, RAMP_LOOP, Mode
from comc_sim.controllers.adaptive.off_mode import OffMode
from comc_sim.controllers.adaptive.service import RampService
from comc_sim.controllers.base import LaneChanges
from comc_sim.corridor.adaptive_spec import AdaptiveSpec
from comc_sim.corridor.scenario import CoMCSpec
from comc_sim.planner.inputs import default_params
from fake_facade import FakeFacade


def idle_strategy() -> OffMode:
    """An off mode whose strategy never holds a vehicle (the rule needs one; its own tests are elsewhere)."""
    strategy = SimpleNamespace(
        name="virtual-platoon", idle=True, start=lambda sim: None, step=lambda sim: None, tables=dict,
        summary=lambda: {"controller": "virtual-platoon"}
    )
    return OffMode(cast(Any, strategy))


def switched_on(off_mode: bool = True, **spec: float) -> tuple[FakeFacade, AdaptiveCoMCController]:
    """CoMC on at 1800 + 480 veh/h (counted at the loops) with three vehicles queued, at 310 s.

    The activation rule reads the base table (``compare_with = "base"``) with the off mode or without.
    """
    spec.setdefault("activation_z", 0.75)
    sim = FakeFacade()
    settings = AdaptiveSpec(ramp_entry_count=False, compare_with="base", **spec)  # type: ignore[arg-type]
    off = idle_strategy() if off_mode else None
    ctl = AdaptiveCoMCController(default_params(), 3, CoMCSpec(), settings, off_mode=off)
    sim.loop_counts = {MAIN_LOOP: 30, RAMP_LOOP: 8}
    sim.loop_speeds_mps = {MAIN_LOOP: 33.3, RAMP_LOOP: 16.7}
    ctl.start(sim)
    sim.advance(ctl, 250.0)
    for i in range(3):
        sim.add(f"ramp.{i}", "ramp", -650.0 - 40.0 * i)
    sim.advance(ctl, 60.0)
    assert ctl.mode is Mode.ACTIVE and ctl.comc is not None and len(ctl.comc.queue.vehicles) == 3
    return sim, ctl


def test_the_rule_counts_platoons_of_the_running_plan_and_holds_until_nobody_waits() -> None:
    rule = RampService(1.0)
    assert not rule.hands_over(11, 12) and rule.switch_offs == 0
    assert rule.hands_over(12, 12) and rule.switch_offs == 1 and rule.hold
    rule.read(3)
    assert rule.hold
    rule.read(0)
    assert not rule.hold
    assert RampService(2.0).hands_over(24, 12) and not RampService(2.0).hands_over(23, 12)
    assert not RampService(0.0).hands_over(500, 12)


def test_a_platoons_worth_waiting_to_enter_hands_the_ramp_over_at_once_and_keeps_comc_off() -> None:
    sim, ctl = switched_on(min_switch_dwell_s=300.0)
    assert ctl.comc is not None
    n = ctl.comc.plan.n
    sim.waiting["ramp"] = n - 1
    sim.advance(ctl, 60.0)
    assert ctl.mode is Mode.ACTIVE and ctl.service.switch_offs == 0  # one short of a platoon
    sim.waiting["ramp"] = n
    sim.advance(ctl, 60.0)  # switched on 120 s ago: the dwell does not hold the hand-over back
    assert ctl.mode is Mode.INACTIVE and ctl.service.switch_offs == 1 and ctl.handed_back == 3
    for i in range(3):
        v = sim.fleet[f"ramp.{i}"]
        assert v.hold_x_m is None and v.lane_changes is LaneChanges.DEFAULT
    sim.waiting["ramp"] = 2
    sim.advance(ctl, 600.0)  # the benefit says on, the dwell has passed, but vehicles still wait
    assert ctl.mode is Mode.INACTIVE
    sim.waiting["ramp"] = 0
    sim.advance(ctl, 60.0)
    assert ctl.mode is Mode.ACTIVE and ctl.summary()["adaptive_service_switch_offs"] == 1


def test_with_the_rule_off_or_no_off_mode_comc_keeps_running_however_many_wait() -> None:
    for sim, ctl in (switched_on(service_backlog_platoons=0.0), switched_on(off_mode=False)):
        sim.waiting["ramp"] = 200
        sim.advance(ctl, 300.0)
        assert ctl.mode is Mode.ACTIVE and ctl.service.switch_offs == 0
