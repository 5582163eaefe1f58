"""The per-vehicle strategies' maths against hand-computed values."""

from __future__ import annotations

import pytest

from comc_sim.controllers.pervehicle.profile import (
    RETIME_STEP_S,
    Bounds,
    clamp_speed_mps,
    crossing_time_s,
    cubic,
    earliest_time_s,
    follow_speed_mps,
    free_time_s,
    next_speed_mps,
    queue_speed_mps,
    schedule_s,
)

BOUNDS = Bounds(v_max_mps=33.33, a_max_mps2=2.75, b_mps2=1.0)


def test_cubic_meets_both_ends() -> None:
    """x(T) = D and v(T) = v_m, whatever the start (integrated numerically)."""
    profile = cubic(400.0, 33.0, 16.0, 20.0)
    dist, v, dt = 0.0, 33.0, 1e-3
    for k in range(20000):
        t = k * dt
        dist += profile.speed_mps(t + dt / 2) * dt
        v = profile.speed_mps(t + dt)
    assert dist == pytest.approx(400.0, abs=1e-3)
    assert v == pytest.approx(16.0, abs=1e-9)


def test_cubic_by_hand() -> None:
    """D = 100 m in 10 s from 10 m/s to 10 m/s: a = 6 (20 * 10 - 200) / 1000 = 0, b = 0."""
    profile = cubic(100.0, 10.0, 10.0, 10.0)
    assert profile.a == pytest.approx(0.0) and profile.b == pytest.approx(0.0)
    # 150 m in 10 s at 10 m/s at both ends: a = 6 (200 - 300) / 1000 = -0.6, b = 0 + 0.6 * 5 = 3
    faster = cubic(150.0, 10.0, 10.0, 10.0)
    assert faster.a == pytest.approx(-0.6) and faster.b == pytest.approx(3.0)
    assert faster.extreme_speeds_mps() == pytest.approx((10.0, 17.5))  # v(5) = 10 + 15 - 7.5


def test_free_time_is_the_constant_acceleration_profile() -> None:
    """2 D / (v0 + v_m): its cubic has no jerk."""
    t = free_time_s(400.0, 33.33, 16.67)
    assert t == pytest.approx(16.0)
    assert cubic(400.0, 33.33, 16.67, t).a == pytest.approx(0.0, abs=1e-9)


def test_fits_checks_speed_and_acceleration() -> None:
    assert not cubic(400.0, 33.33, 16.67, 16.0).fits(BOUNDS)  # a constant -1.04 m/s^2: just over b = 1
    assert cubic(800.0, 33.33, 16.67, 32.0).fits(BOUNDS)  # -0.52 m/s^2
    assert not cubic(150.0, 10.0, 10.0, 10.0).fits(Bounds(15.0, 2.75, 1.0))  # peaks at 17.5 m/s
    assert not cubic(100.0, 10.0, 10.0, 60.0).fits(BOUNDS)  # would have to reverse


def test_schedule_takes_the_later_of_earliest_arrival_and_predecessor() -> None:
    easy = Bounds(20.0, 2.75, 2.75)  # at its top speed already: 400 m take 20 s at the earliest
    slot, fits = schedule_s(100.0, 400.0, 20.0, 20.0, after_s=0.0, bounds=easy)
    assert fits and slot == pytest.approx(120.0)  # 400 m at 20 m/s
    slot, fits = schedule_s(100.0, 400.0, 20.0, 20.0, after_s=125.0, bounds=easy)
    assert fits and slot == pytest.approx(125.0)


def test_schedule_moves_an_unfit_time_later() -> None:
    """525 m from 21.4 m/s with 56.4 s to go: that cubic brakes at 1.5 m/s^2 > b; a later one fits."""
    assert not cubic(525.0, 21.4, 16.67, 56.4).fits(BOUNDS)
    slot, fits = schedule_s(0.0, 525.0, 21.4, 16.67, after_s=56.4, bounds=BOUNDS)
    assert fits and slot > 56.4 + RETIME_STEP_S / 2
    assert cubic(525.0, 21.4, 16.67, slot).fits(BOUNDS)
    assert not cubic(525.0, 21.4, 16.67, slot - RETIME_STEP_S).fits(BOUNDS)  # the first that fits
    # from 33.33 to 16.67 m/s in 400 m takes 1.04 m/s^2 > b at least: no time fits; the constrained one
    slot, fits = schedule_s(0.0, 400.0, 33.33, 16.67, after_s=0.0, bounds=BOUNDS)
    assert not fits and slot == pytest.approx(free_time_s(400.0, 33.33, 16.67))


def test_earliest_time_by_hand() -> None:
    """0 -> 16.67 m/s within 16.67 m/s: 6.06 s at 2.75 m/s^2 over 50.5 m, then 749.5 m at 16.67 m/s."""
    ramp = Bounds(16.67, 2.75, 1.0)
    expected = 16.67 / 2.75 + (800 - 16.67**2 / 5.5) / 16.67
    assert earliest_time_s(800.0, 0.0, 16.67, ramp) == pytest.approx(expected)
    # 33.33 -> 16.67 within 33.33: cruise, then 16.67 s braking at 1 m/s^2 over 416.7 m
    main = Bounds(33.33, 2.75, 1.0)
    expected = 16.66 + (800 - 416.61) / 33.33
    assert earliest_time_s(800.0, 33.33, 16.67, main) == pytest.approx(expected, abs=0.01)
    assert earliest_time_s(100.0, 33.33, 16.67, main) == free_time_s(100.0, 33.33, 16.67)  # cannot shed it


def test_next_speed_follows_the_cubic_within_bounds() -> None:
    profile = cubic(400.0, 30.0, 20.0, 16.0)  # a = 0, b = -0.625 m/s^2
    v = next_speed_mps(400.0, 30.0, 20.0, 16.0, 0.1, BOUNDS)
    assert v == pytest.approx(30.0 + profile.b * 0.1 + profile.a * 0.005) and v == pytest.approx(29.9375)
    assert next_speed_mps(0.5, 16.7, 16.67, 0.05, 0.1, BOUNDS) == 16.67  # under a step left: v_m ...
    assert next_speed_mps(0.5, 20.0, 16.67, 0.05, 0.1, BOUNDS) == pytest.approx(19.9)  # ... within b
    assert next_speed_mps(10.0, 30.0, 16.67, 1.0, 0.1, BOUNDS) == pytest.approx(29.9)  # braking at b


def test_clamp_and_follow_speed() -> None:
    assert clamp_speed_mps(40.0, 30.0, 0.1, BOUNDS) == pytest.approx(30.275)
    assert clamp_speed_mps(0.0, 30.0, 0.1, BOUNDS) == pytest.approx(29.9)
    assert clamp_speed_mps(50.0, 33.3, 0.1, BOUNDS) == pytest.approx(33.33)
    # gap 40 m at 20 m/s behind a 15 m/s leader: desired 1.5 + 0.9 * 20 = 19.5 m; 15 + 20.5 / 2
    assert follow_speed_mps(40.0, 20.0, 15.0, 1.5, 0.9, 2.0, 20.0) == pytest.approx(25.25)
    # ... unless that speed cannot be shed at 1 m/s^2 over the 20.5 m: 15 + sqrt(41)
    assert follow_speed_mps(40.0, 20.0, 15.0, 1.5, 0.9, 2.0, 1.0) == pytest.approx(15 + 41**0.5)


def test_crossing_time() -> None:
    assert crossing_time_s(100.0, -390.0, -400.0, 20.0) == pytest.approx(99.5)


@pytest.mark.parametrize("room_m, leader_mps", [(0.0, 0.0), (2.0, 0.0), (10.0, 0.0), (3.0, 2.0), (20.0, 6.0)])
def test_queue_speed_keeps_the_time_gap_and_the_distance_to_brake_to_the_leader(
    room_m: float, leader_mps: float
) -> None:
    v = queue_speed_mps(room_m, leader_mps, 0.9, 1.0)
    assert v >= 0.0
    assert 0.9 * v + (v**2 - leader_mps**2) / 2.0 == pytest.approx(room_m, abs=1e-9)


def test_queue_speed_is_zero_without_room_behind_a_standing_leader() -> None:
    assert queue_speed_mps(-1.0, 0.0, 0.9, 1.0) == 0.0
    assert queue_speed_mps(0.0, 3.0, 0.9, 1.0) > 0.0  # a moving leader leaves its own braking distance
