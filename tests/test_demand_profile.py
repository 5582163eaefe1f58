"""Time-varying demand: piecewise profiles, Poisson within each piece, constant scenarios unchanged."""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest

from comc_sim.config import ConfigError
from comc_sim.corridor.demand import arrivals
from comc_sim.corridor.demand_profile import check_profile, flow_at, mean_flow_vph, pieces
from comc_sim.corridor.scenario import RunScenario, load_scenario

PEAK = ((0.0, 1600.0), (3600.0, 1800.0), (7200.0, 1600.0))


def with_profiles(
    sc: RunScenario, main: tuple[tuple[float, float], ...], ramp: tuple[tuple[float, float], ...]
) -> RunScenario:
    return dataclasses.replace(
        sc, demand=dataclasses.replace(sc.demand, main_profile=main, ramp_profile=ramp)
    )


def digest(sc: RunScenario, seed: int) -> str:
    return hashlib.sha256(repr([(a.veh_id, a.depart_s) for a in arrivals(sc, seed)]).encode()).hexdigest()[
        :16
    ]


@pytest.mark.parametrize(
    ("name", "seed", "count", "sha"),
    [
        ("1A", 1, 3750, "fcae73dc62931502"),
        ("2C", 1, 4539, "500a994e79d7eaad"),
        ("2C", 7, 4522, "8864822985621d4a"),
    ],
)
def test_constant_scenarios_keep_their_arrivals(name: str, seed: int, count: int, sha: str) -> None:
    """Pinned from the code before profiles existed (main at c5bea9d)."""
    sc = load_scenario(name)
    assert len(arrivals(sc, seed)) == count and digest(sc, seed) == sha


def test_a_one_piece_profile_is_the_constant_demand() -> None:
    sc = load_scenario("2C")
    one = with_profiles(sc, ((0.0, 1800.0),), ((0.0, 500.0),))
    assert digest(one, 3) == digest(sc, 3)


def test_profile_lookups() -> None:
    assert [flow_at(PEAK, 0.0, t) for t in (0.0, 3599.9, 3600.0, 9000.0)] == [1600.0, 1600.0, 1800.0, 1600.0]
    assert flow_at((), 500.0, 100.0) == 500.0
    assert mean_flow_vph(PEAK, 0.0, 3300.0, 3900.0) == pytest.approx(1700.0)
    assert pieces(PEAK, 0.0, 5000.0) == [(0.0, 3600.0, 1600.0), (3600.0, 5000.0, 1800.0)]


def test_each_piece_draws_at_its_own_rate_and_a_seed_repeats_itself() -> None:
    sc = load_scenario("peak")
    counts = []
    for seed in range(20):
        ramp = np.array([a.depart_s for a in arrivals(sc, seed) if a.stream == "ramp"])
        counts.append(np.histogram(ramp, bins=[0.0, 3600.0, 7200.0, 10800.0])[0])
    mean = np.mean(counts, axis=0)
    expected = np.array([300.0, 500.0, 300.0])
    assert np.all(np.abs(mean - expected) < 4 * np.sqrt(expected / 20))
    assert digest(sc, 5) == digest(sc, 5)
    assert digest(sc, 5) != digest(sc, 6)


def test_the_mainline_profile_leaves_the_ramp_arrivals_alone() -> None:
    sc = load_scenario("2C")
    surged = with_profiles(sc, PEAK, ())
    ramp = [(a.veh_id, a.depart_s) for a in arrivals(sc, 2) if a.stream == "ramp"]
    assert ramp == [(a.veh_id, a.depart_s) for a in arrivals(surged, 2) if a.stream == "ramp"]


@pytest.mark.parametrize(
    ("profile", "message"),
    [
        (((5.0, 100.0),), r"main_profile\[0\]: start_s = 5 s; the first piece must start at 0 s"),
        (
            ((0.0, 100.0), (0.0, 200.0)),
            r"main_profile\[1\]: start_s = 0 s is out of range; allowed \(0, 86400\]",
        ),
        (((0.0, -1.0),), r"main_profile\[0\]: flow_vph = -1 is out of range; allowed \[0.0, 5000\] veh/h"),
        (((0.0, 1.0, 2.0),), r"main_profile\[0\] = \[0.0, 1.0, 2.0\]: expected \[start_s, flow_vph\]"),
    ],
)
def test_bad_profiles_say_which_piece_and_what_is_allowed(
    profile: tuple[tuple[float, ...], ...], message: str
) -> None:
    with pytest.raises(ConfigError, match=message):
        check_profile("main_profile", profile)  # type: ignore[arg-type]
