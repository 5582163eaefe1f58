"""The multi-lane results tables and figure, on made-up run rows (the batches are scripts, not tests)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from comc_sim.experiments.multilane_results import (
    NO_COURTESY,
    change_table,
    comparison_table,
    one_lane_scenario,
)
from comc_sim.plots.multilane import plot_multilane_changes

SAFE = {"collisions": 0, "teleports": 0, "emergency_brakes": 0}


def runs() -> pd.DataFrame:
    rows = []
    for seed, jitter in ((1, -1.0), (2, 1.0)):
        for controller, main, ramp in (
            ("base", 100.0, 40.0),
            (NO_COURTESY, 20.0, 80.0),
            ("comc-oracle", 10.0, 60.0),
        ):
            rows.append(
                {"scenario": "2L-2C", "controller": controller, "seed": seed,
                 "mainline_delay_s": main + jitter, "ramp_delay_s": ramp + jitter,
                 "overall_delay_s": (main + ramp) / 2 + jitter,
                 "throughput_vph": 4000.0, "gap_intrusions": 0 if controller != "base" else None, **SAFE}
            )  # fmt: skip
    return pd.DataFrame(rows)


def test_comparison_averages_seeds_and_sums_counts_in_variant_order() -> None:
    table = comparison_table(runs().assign(emergency_brakes=[0, 0, 1, 0, 0, 2]))
    assert list(table["controller"]) == ["base", NO_COURTESY, "comc-oracle"]
    comc = table.set_index("controller").loc["comc-oracle"]
    assert comc["mainline_delay_s"] == pytest.approx(10.0)
    assert comc["seeds"] == 2 and comc["emergency_brakes"] == 3


def test_changes_against_base_beside_one_lane() -> None:
    one_lane = pd.DataFrame(
        {"scenario": ["2C", "2C"], "controller": ["base", "comc-oracle"], "mainline_delay_s": [200.0, 20.0],
         "ramp_delay_s": [50.0, 100.0], "overall_delay_s": [150.0, 30.0]}
    )  # fmt: skip
    changes = change_table(comparison_table(runs()), one_lane)
    row = changes[(changes["controller"] == "comc-oracle") & (changes["stream"] == "mainline")].iloc[0]
    assert row["change_pct"] == pytest.approx(-90.0)
    assert row["one_lane_scenario"] == "2C" and row["one_lane_change_pct"] == pytest.approx(-90.0)
    assert set(changes["controller"]) == {NO_COURTESY, "comc-oracle"}
    assert change_table(comparison_table(runs()))["one_lane_change_pct"].isna().all()


def test_one_lane_scenario_of_the_same_per_lane_demand() -> None:
    assert one_lane_scenario("2L-2C") == "2C"
    assert one_lane_scenario("3L-2C") == "2C"


def test_change_figure_is_drawn(tmp_path: Path) -> None:
    out = plot_multilane_changes(change_table(comparison_table(runs())), tmp_path / "changes.png")
    assert out.stat().st_size > 10_000
