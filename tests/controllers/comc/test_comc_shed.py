"""A member on the ramp behind a member no longer held on its plan sheds its closing speed there.

2C, seed 4, t = 5597.8-5603 s (the one emergency brake of the paper experiment's 60 CoMC runs):
members 778-780 of a 19-member platoon missed the gap beside a through lane slowed to 16-17 m/s
and braked under W99 on the acceleration lane; ramp.781, still on the ramp at h_C (W99's threshold
CC0 + CC1 v) without the safe speed, kept v_C, reached MP 2.05 m/s faster than ramp.780 at 20.7 m
and was braked by W99 at 9 m/s^2 two seconds later. On the fake facade (:mod:`fake_facade`).
"""

from __future__ import annotations

import math

import pytest

from comc_sim.controllers.comc.guards import shed_speed_mps
from comc_sim.controllers.comc.merge import Merging
from comc_sim.controllers.comc.platoon import PlatoonDriver
from comc_sim.controllers.comc.queue import place_spacing_m
from comc_sim.controllers.comc.state import Counters, Cycle, CyclePhase, Member, MemberPhase
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for
from fake_facade import FakeFacade

PARAMS = default_params()  # CC0 = 1.5 m, CC1 = 0.9 s
PLAN = plan_for(PARAMS, 1800, 500)  # 2C
V_C = PLAN.v_c_mps
FOLLOWING_M = PARAMS.cc0 + PARAMS.cc1 * V_C
"""W99's following distance at v_C: the gap of two members at h_C (22.25 m)."""
DT_S = 0.1


@pytest.mark.parametrize(
    ("leader", "gap", "expected"),
    [
        (20.0, FOLLOWING_M, 20.0),  # at h_C: the leader's speed
        (20.0, FOLLOWING_M - 2.0, 20.0),  # inside: the leader's speed, no less
        (20.0, FOLLOWING_M + 8.0, 24.0),  # 4 m/s shed at 1 m/s^2 over 8 m
        (0.0, FOLLOWING_M + 200.0, 20.0),  # a standing leader 200 m further: slowed, not stopped
    ],
)
def test_shed_speed(leader: float, gap: float, expected: float) -> None:
    assert shed_speed_mps(leader, gap, V_C, PARAMS) == pytest.approx(expected, rel=1e-12)


def _platoon(ahead_phase: MemberPhase, ahead_safe: bool) -> tuple[FakeFacade, PlatoonDriver, Cycle]:
    """ramp.780 on the acceleration lane, ramp.781 on the ramp behind it at h_C, as at t = 5600.2 s.

    A through-lane vehicle just ahead of ramp.780, so ramp.780 finds no gap; it brakes at 1.8 m/s^2.
    """
    sim = FakeFacade(dt_s=DT_S)
    sim.add("ramp.780", "ramp", 3.46, speed_mps=22.86)
    sim.add("ramp.781", "ramp", 3.46 - PARAMS.length - 21.92, speed_mps=V_C)
    sim.add("main.2790", "main", 3.46 + PARAMS.length + 3.0, speed_mps=22.86)
    counters = Counters()
    merging = Merging(PLAN, PARAMS, place_spacing_m(PARAMS.length, PARAMS.cc0), DT_S, counters)
    driver = PlatoonDriver(PLAN, PARAMS, merging, counters)
    ahead = Member("ramp.780", 0, -300.0, 0.0, 1.0, 0.0, phase=ahead_phase, x_est_m=3.46)
    ahead.safe_speed = ahead.missed_gap = ahead_safe
    x_781 = sim.x_m("ramp.781")
    behind = Member("ramp.781", 1, -320.0, 0.0, 1.0, -x_781 / V_C, phase=MemberPhase.CRUISING, x_est_m=x_781)
    sim.set_speed("ramp.780", 22.86)
    sim.set_speed("ramp.781", V_C)
    sim.set_speed("main.2790", 22.86)
    sim.set_safe_speed("ramp.780", ahead_safe)
    sim.set_safe_speed("ramp.781", False)  # as launched
    cycle = Cycle(0, 0.0, "main.2801", [], 2, phase=CyclePhase.RELEASED, members=[ahead, behind])
    return sim, driver, cycle


def _step(sim: FakeFacade, driver: PlatoonDriver, cycle: Cycle) -> None:
    """One decision step while the through lane brakes at 1.8 m/s^2 (ramp.780 matches it)."""
    through = sim.fleet["main.2790"]
    through.command_mps = max(0.0, through.speed_mps - 1.8 * DT_S)
    sim.advance(_Steer(driver, cycle), DT_S)


def _drive_to_mp(sim: FakeFacade, driver: PlatoonDriver, cycle: Cycle) -> float:
    """Step until ramp.781 passes MP; its speed minus ramp.780's in the last step before (m/s)."""
    closing = math.nan
    while sim.x_m("ramp.781") < 0:
        closing = sim.speed_mps("ramp.781") - sim.speed_mps("ramp.780")
        _step(sim, driver, cycle)
        assert sim.now_s < 5.0
    return closing


class _Steer:
    """The platoon driver as the fake facade's controller (one cycle, every step a slow one)."""

    def __init__(self, driver: PlatoonDriver, cycle: Cycle) -> None:
        self.driver, self.cycle = driver, cycle

    def step(self, sim: FakeFacade) -> None:
        self.driver.steer(sim, sim.time_s(), DT_S, self.cycle, slow=True)


def test_behind_a_late_merger_the_member_reaches_mp_without_closing_speed() -> None:
    sim, driver, cycle = _platoon(MemberPhase.LATE_MERGE, ahead_safe=True)
    behind = cycle.members[1]
    _step(sim, driver, cycle)
    _step(sim, driver, cycle)  # ramp.780 has slowed with the through lane
    assert behind.phase is MemberPhase.SHEDDING and behind.guarded
    assert not sim.fleet["ramp.781"].safe_speed  # on the ramp: still without the safe speed
    closing = _drive_to_mp(sim, driver, cycle)
    assert closing < 0.5  # was v_C against a braking leader: 2.05 m/s at MP in the measured case
    assert sim.fleet["ramp.781"].safe_speed  # past MP: W99 takes over
    assert behind.phase is not MemberPhase.SHEDDING
    assert driver._counters.guard_interventions == 1


def test_behind_a_member_held_on_its_plan_nothing_changes() -> None:
    sim, driver, cycle = _platoon(MemberPhase.CRUISING, ahead_safe=False)
    sim.set_speed("ramp.780", V_C)
    sim.fleet["ramp.780"].speed_mps = V_C
    sim.fleet["main.2790"].x_m += 100.0  # room ahead: the held member changes lanes as planned
    for _ in range(5):
        sim.advance(_Steer(driver, cycle), DT_S)
    assert cycle.members[1].phase is MemberPhase.CRUISING and not cycle.members[1].guarded
    assert sim.fleet["ramp.781"].command_mps == pytest.approx(V_C)
