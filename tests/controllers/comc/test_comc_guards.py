"""The gap rules of CoMC as pure functions: ramp gap guard, chain guard, merge gaps."""

from __future__ import annotations

import pytest

from comc_sim.controllers.comc.guards import (
    CHAIN_CLEAR_M,
    chain_gap_ok,
    classify_ahead,
    may_wait,
    merge_gap_ahead_m,
    merge_gap_m,
    ramp_gap_ok,
)
from comc_sim.controllers.comc.state import Ahead
from comc_sim.planner.inputs import default_params

PARAMS = default_params()  # CC0 = 1.5 m, CC1 = 0.9 s, b = 2.75 m/s^2


@pytest.mark.parametrize(
    ("speed", "leader", "gap", "ok"),
    [
        (25.0, 25.0, 1.5 + 0.9 * 25.0, True),  # the platoon at h_C: same speed, W99's threshold
        (25.0, 30.0, 13.0, True),  # a faster leader, beyond CC0 + CC1 v / 2
        (25.0, 25.0, 1.5 + 0.45 * 25.0 - 0.1, False),  # cut in closer than CC0 + CC1 v / 2
        (25.0, 22.0, 1.5 + 0.9 * 25.0 + 7.5, True),  # 3 m/s closing: needs 4.5 + 3 m more
        (25.0, 22.0, 1.5 + 0.9 * 25.0 + 7.4, False),
    ],
)
def test_chain_guard_hands_back_a_vehicle_closing_in(
    speed: float, leader: float, gap: float, ok: bool
) -> None:
    assert chain_gap_ok(speed, leader, gap, PARAMS) is ok


@pytest.mark.parametrize(("gap", "ok"), [(1.5 + 0.5 * 20.0, True), (1.5 + 0.5 * 20.0 - 0.01, False)])
def test_ramp_gap_guard_keeps_cc0_plus_half_a_second(gap: float, ok: bool) -> None:
    assert ramp_gap_ok(gap, 20.0, PARAMS) is ok


@pytest.mark.parametrize(
    ("follower", "leader", "late", "expected"),
    [
        (20.0, 20.0, False, 1.5 + 0.45 * 20.0),  # half the following distance, no closing speed
        (20.0, 15.0, False, 1.5 + 0.45 * 20.0 + 25.0 / 5.5),  # + closing^2 / 2b
        (20.0, 20.0, True, 1.5 + 0.9 * 20.0),  # late: the whole following distance
        (20.0, 10.0, True, 1.5 + 0.9 * 20.0 + 100.0 / 11.0),  # closing shed at 2 b
        (10.0, 20.0, False, 1.5 + 0.45 * 10.0),  # a faster leader adds nothing
    ],
)
def test_merge_gap(follower: float, leader: float, late: bool, expected: float) -> None:
    assert merge_gap_m(follower, leader, late, PARAMS) == pytest.approx(expected, rel=1e-12)


def test_a_late_merger_not_free_to_accelerate_leaves_the_follower_b_alone() -> None:
    """Behind a through-lane vehicle slower than the follower the member cannot pull away: b, not 2 b."""
    blocked = merge_gap_m(26.0, 0.5, True, PARAMS, leader_free=False)
    assert blocked == pytest.approx(1.5 + 0.9 * 26.0 + 25.5**2 / 5.5, rel=1e-12)
    assert blocked > merge_gap_m(26.0, 0.5, True, PARAMS) + 50.0


@pytest.mark.parametrize(
    ("member", "leader", "late", "expected"),
    [
        (20.0, 20.0, True, 1.5 + 0.9 * 20.0),  # no closing speed: as merge_gap_m
        (20.0, 10.0, True, 1.5 + 0.9 * 20.0 + 100.0 / 5.5),  # late: closing shed at b, not 2 b
        (20.0, 15.0, False, 1.5 + 0.45 * 20.0 + 25.0 / 5.5),  # planned: as merge_gap_m
    ],
)
def test_merge_gap_ahead(member: float, leader: float, late: bool, expected: float) -> None:
    assert merge_gap_ahead_m(member, leader, late, PARAMS) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("gap", "speed", "leader", "ahead"),
    [
        (CHAIN_CLEAR_M, 23.0, 23.0, Ahead.CLEAR),
        (CHAIN_CLEAR_M - 1.0, 23.0, 23.0, Ahead.WATCH),  # close: watched every step
        (CHAIN_CLEAR_M + 50.0, 23.0, 20.0, Ahead.WATCH),  # far but slower
    ],
)
def test_classify_ahead(gap: float, speed: float, leader: float, ahead: Ahead) -> None:
    assert classify_ahead(gap, speed, leader) is ahead


def test_only_clear_or_a_held_chain_ahead_may_wait() -> None:
    assert may_wait(Ahead.CLEAR, False) and may_wait(Ahead.CHAIN, True)
    assert not may_wait(Ahead.CHAIN, False) and not may_wait(Ahead.WATCH, True)
