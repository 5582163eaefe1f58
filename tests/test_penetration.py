"""The penetration sweep's aggregation, against hand-made runs."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.experiments.penetration import break_even, demand_name, penetration_table
from comc_sim.plots.penetration import plot_penetration


def runs() -> pd.DataFrame:
    """2C (1800 + 500 veh/h): base 20 s everywhere; CoMC 30, 18, 10 s at 20, 60, 100 %; two seeds each."""
    rows = []
    for share, comc, p95 in ((0.2, 30.0, 900.0), (0.6, 18.0, 300.0), (1.0, 10.0, 150.0)):
        for seed, noise in ((1, -1.0), (2, 1.0)):
            for controller, overall in (("base", 20.0), ("comc-oracle", comc)):
                rows.append(
                    {
                        "controller": controller, "seed": seed, "main_vph": 1800.0, "ramp_vph": 500.0,
                        "cav_share": share, "mainline_delay_s": overall, "ramp_delay_s": overall,
                        "overall_delay_s": overall + noise, "collisions": 0, "teleports": 0,
                        "emergency_brakes": seed, "ramp_delay_p95_s": p95 if controller != "base" else 100.0,
                    }
                )  # fmt: skip
    return pd.DataFrame(rows)


def test_demand_names_are_table_ivs() -> None:
    assert demand_name(1800.0, 500.0) == "2C" and demand_name(1600.0, 300.0) == "1A"
    assert demand_name(1700.0, 450.0) == "1700+450"


def test_the_table_averages_over_seeds_per_share() -> None:
    table = penetration_table(runs())
    assert len(table) == 6
    row = table[(table["controller"] == "comc-oracle") & (table["cav_share"] == 0.6)].iloc[0]
    assert row["demand"] == "2C" and row["seeds"] == 2
    assert row["overall_delay_s"] == pytest.approx(18.0)
    # two seeds at -1 and +1: s = sqrt(2), t(0.975, 1) = 12.706 -> 12.706 * sqrt(2) / sqrt(2)
    assert row["overall_delay_s_ci95"] == pytest.approx(12.7062, rel=1e-4)
    assert row["emergency_brakes"] == 3


def test_break_even_is_the_lowest_share_from_which_comc_always_wins() -> None:
    assert break_even(penetration_table(runs())) == {"2C": 0.6}
    # with the operator's wait limit: at 60 % the ramp's 95th percentile (300 s) is beyond 240 s
    assert break_even(penetration_table(runs()), wait_limit_s=240.0) == {"2C": 1.0}
    assert math.isnan(break_even(penetration_table(runs()), wait_limit_s=100.0)["2C"])
    table = penetration_table(runs())
    assert math.isnan(table["collisions_near_control"].iloc[0])  # runs made before the count
    worse = runs()
    worse.loc[worse["controller"] == "comc-oracle", "overall_delay_s"] += 20.0
    assert math.isnan(break_even(penetration_table(worse))["2C"])


def test_the_figure_is_drawn(tmp_path: Path) -> None:
    out = plot_penetration(penetration_table(runs()), tmp_path / "p.png")
    assert out.stat().st_size > 10_000
