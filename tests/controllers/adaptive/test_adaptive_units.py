"""The adaptive controller's pure parts against hand-computed values: estimator, activation, regime."""

from __future__ import annotations

import dataclasses
import math

import pytest

from comc_sim.controllers.adaptive.activation import decide
from comc_sim.controllers.adaptive.estimator import Interval, LoopEstimator, dispersion, estimate
from comc_sim.controllers.adaptive.regime import Regime, change_window_s, outside_band
from comc_sim.controllers.adaptive.room import MARGIN_PLACES, places_for, room_for
from comc_sim.corridor.adaptive_spec import AdaptiveSpec
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for


def intervals(counts: list[int], speeds: list[float] | None = None, period: float = 60.0) -> list[Interval]:
    speeds = speeds or [30.0] * len(counts)
    pairs = enumerate(zip(counts, speeds, strict=True))
    return [Interval((i + 1) * period, period, c, v) for i, (c, v) in pairs]


# ---- estimator -------------------------------------------------------------------------------------
def test_flow_se_and_speed_over_the_last_intervals_that_fit() -> None:
    est = estimate(intervals([10, 20, 30], [30.0, 20.0, 25.0]), window_s=120.0)
    assert est is not None
    assert est.flow_vph == pytest.approx(50 / 120 * 3600)  # 1500 veh/h
    assert est.se_vph == pytest.approx(math.sqrt(50) / 120 * 3600)  # 212.1 veh/h
    assert est.speed_mps == pytest.approx((20 * 20 + 30 * 25) / 50)  # 23.0 m/s, count-weighted
    assert est.covered_s == 120.0


def test_a_window_longer_than_the_data_covers_what_there_is() -> None:
    est = estimate(intervals([10, 20, 30]), window_s=300.0)
    assert est is not None
    assert (est.flow_vph, est.covered_s) == (pytest.approx(1200.0), 180.0)


def test_an_empty_window_is_uncertain_not_certain() -> None:
    est = estimate(intervals([0]), window_s=60.0)
    assert est is not None
    assert est.flow_vph == 0.0
    assert est.se_vph == pytest.approx(60.0)  # sqrt(max(0, 1)) / 60 s
    assert math.isnan(est.speed_mps)
    assert est.shifted(-2.0) == 0.0
    assert est.shifted(1.0) == pytest.approx(60.0)


def test_no_estimate_without_an_interval_that_fits() -> None:
    assert estimate([], 300.0) is None
    assert estimate(intervals([5]), 30.0) is None


def test_the_history_forgets_old_intervals() -> None:
    loop = LoopEstimator(history_s=180.0)
    for interval in intervals([100, 1, 1, 1]):
        loop.add(interval)
    assert [i.count for i in loop.intervals] == [1, 1, 1]


# ---- activation --------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("active", "low", "high", "expected"),
    [
        (False, 1.5, 9.0, True),  # on: the cautious benefit above on_s
        (False, 0.5, 9.0, False),  # off stays off inside the band
        (True, -3.0, 0.5, True),  # on stays on inside the band
        (True, -3.0, -0.5, False),  # off: the generous benefit below off_s
    ],
)
def test_the_rule_switches_with_hysteresis(active: bool, low: float, high: float, expected: bool) -> None:
    assert decide(active, low, high, on_s=1.0, off_s=0.0) is expected


# ---- regime ------------------------------------------------------------------------------------------
def test_the_band_needs_both_the_relative_and_the_standard_error_margin() -> None:
    est = estimate(intervals([5, 5, 5, 5, 8]), 300.0)  # 336 veh/h, se 69.4
    assert est is not None
    assert not outside_band(est, 300.0, 0.1, 2.0)  # 36 > 30 but < 138.8
    assert outside_band(est, 300.0, 0.1, 0.5)


def test_the_change_is_placed_where_two_rates_are_most_likely() -> None:
    data = intervals([5] * 10 + [10] * 3)
    assert change_window_s(data, 900.0) == 180.0
    assert change_window_s(intervals([5] * 10), 900.0) == 600.0  # no split: all of it


def test_a_step_is_followed_within_five_minutes() -> None:
    """300 veh/h for 10 min, then 600 (5 then 10 per minute).

    Within the first regime the input follows the growing window (up to 900 s) beyond the 10 % band:
    2 min in, 70 veh in 720 s read 350 (> 330); 4 min in, 90 veh in 840 s read 385.7 (> 385). 5 min
    in, the 300 s window reads 600, 214.3 above 385.7, beyond 2.5 se (2.5 x 84.9 = 212.1): a change,
    placed at 600 s by the likelihood split, with a plan window of new data already: the input is 600.
    """
    spec = AdaptiveSpec()
    regime, loop = Regime(spec), LoopEstimator(900.0)
    proposals = []
    for interval in intervals([5] * 10 + [10] * 6):
        loop.add(interval)
        proposed = regime.proposal(loop, interval.end_s)
        if proposed is not None:
            regime.input_vph = proposed
            proposals.append((interval.end_s, round(proposed, 6)))
    assert proposals == [(60.0, 300.0), (720.0, 350.0), (840.0, 385.714286), (900.0, 600.0)]
    assert regime.start_s == 600.0


def test_after_a_change_the_input_waits_for_a_plan_window_of_new_data() -> None:
    """300 then 1200 veh/h (5 then 20 per minute).

    1 min in, the growing window (70 veh in 660 s) reads 381.8, beyond 10 %: the input follows. 2 min
    in, the 300 s window reads 660, 278 above, beyond 2.5 se (2.5 x 89.0): a change, placed at 600 s;
    the input waits (no move at 780 and 840 s) for 300 s of new data, then takes their 1200.
    """
    spec = AdaptiveSpec()
    regime, loop = Regime(spec), LoopEstimator(900.0)
    regime.input_vph = 300.0
    moves = []
    for interval in intervals([5] * 10 + [20] * 5):
        loop.add(interval)
        proposed = regime.proposal(loop, interval.end_s)
        if proposed is not None:
            regime.input_vph = proposed
            moves.append((interval.end_s, round(proposed, 6)))
    assert moves == [(660.0, 381.818182), (900.0, 1200.0)]
    assert regime.start_s == 600.0


# ---- dispersion ----------------------------------------------------------------------------------------
def test_the_dispersion_is_poissons_at_least_and_ignores_a_step() -> None:
    assert dispersion(intervals([5] * 12)) == 1.0  # no variance: never less than Poisson
    assert dispersion(intervals([5, 15] * 3)) == 1.0  # too few intervals to tell
    assert dispersion(intervals([5, 15] * 6)) == pytest.approx(50.0 / 10.0)  # (10^2 / 2) / mean 10
    assert dispersion(intervals([5] * 6 + [15] * 6)) == pytest.approx(1.0)  # a step: var 100 / 22


def test_an_overdispersed_estimate_widens_the_standard_error_only() -> None:
    loop = LoopEstimator(history_s=1800.0)
    for interval in intervals([5, 15] * 6):
        loop.add(interval)
    plain, wide = loop.estimate(300.0), loop.estimate(300.0, overdispersed=True)
    assert plain is not None and wide is not None
    assert wide.flow_vph == plain.flow_vph == pytest.approx(55 / 300 * 3600)  # 15+5+15+5+15 in 5 min
    assert wide.se_vph == pytest.approx(plain.se_vph * math.sqrt(5.0))


def test_a_restarted_regime_takes_the_flow_and_dates_its_start_a_plan_window_back() -> None:
    regime = Regime(AdaptiveSpec())
    regime.restart(480.0, 1000.0)
    assert (regime.input_vph, regime.start_s) == (480.0, 700.0)


# ---- the ramp's room for a plan's queue ---------------------------------------------------------------
def test_a_plan_needs_room_for_n_plus_7() -> None:
    spacing_m, ramp_m = 7.87, 700.0
    plan = plan_for(default_params(), 1800.0, 500.0)
    braking_m = plan.braking_distance_m
    for n, places, fits in ((17, 24, True), (17, 23, False), (4, 11, True), (4, 10, False)):
        wait_m = ramp_m - braking_m - (places + MARGIN_PLACES + 0.5) * spacing_m  # `places` places
        sized = dataclasses.replace(plan, n=n, wait_position_m=wait_m)
        assert places_for(wait_m, braking_m, spacing_m, ramp_m) == places
        assert room_for(sized, spacing_m, ramp_m) is fits
