"""Poisson demand: exponential headways at the scenario's flows, one seed in."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from comc_sim.corridor.demand import arrivals, poisson_times_s
from comc_sim.corridor.scenario import load_scenario


def test_headways_are_exponential_at_the_flow() -> None:
    times = poisson_times_s(1800.0, 36000.0, np.random.default_rng(7))
    headways = np.diff(times)
    # 18000 expected arrivals: the count is within 4 sigma, the headways pass a KS test for Exp(2 s)
    assert abs(len(times) - 18000) < 4 * np.sqrt(18000)
    assert stats.kstest(headways, "expon", args=(0, 2.0)).pvalue > 1e-3


def test_counts_over_seeds_match_poisson_mean_and_variance() -> None:
    sc = load_scenario("2C").with_duration(600.0)
    counts = np.array(
        [[sum(a.stream == s for a in arrivals(sc, seed)) for s in ("main", "ramp")] for seed in range(200)]
    )
    lam = np.array([1800.0, 500.0]) * 600.0 / 3600.0
    se = np.sqrt(lam / 200)
    assert np.all(np.abs(counts.mean(axis=0) - lam) < 4 * se)
    # Poisson: variance equals the mean (dispersion test, loose enough never to flake at 200 seeds)
    assert np.all(np.abs(counts.var(axis=0, ddof=1) / lam - 1.0) < 0.35)


def test_same_seed_same_demand_other_seed_differs() -> None:
    sc = load_scenario("1A").with_duration(900.0)
    assert arrivals(sc, 3) == arrivals(sc, 3)
    assert arrivals(sc, 3) != arrivals(sc, 4)


def test_changing_ramp_flow_keeps_mainline_arrivals() -> None:
    a = load_scenario("2A").with_duration(900.0)
    b = load_scenario("2C").with_duration(900.0)
    main_a = [x.depart_s for x in arrivals(a, 1) if x.stream == "main"]
    main_b = [x.depart_s for x in arrivals(b, 1) if x.stream == "main"]
    assert main_a == main_b


@pytest.mark.parametrize("flow_vph", [0.0])
def test_zero_flow_gives_no_vehicles(flow_vph: float) -> None:
    assert len(poisson_times_s(flow_vph, 3600.0, np.random.default_rng(0))) == 0
