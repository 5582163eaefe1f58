"""The strategies' tables from run summaries (synthetic, hand-checked)."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.experiments.strategies_results import best_table, comparison_table
from script_loader import load_script


def runs() -> pd.DataFrame:
    rows = []
    delays_by = {"base": (10.0, 12.0), "virtual-platoon": (4.0, 6.0), "comc-oracle": (8.0, 8.0)}
    for controller, delays in delays_by.items():
        for seed, delay in enumerate(delays, start=1):
            rows.append(
                {
                    "scenario": "2C", "controller": controller, "seed": seed, "overall_delay_s": delay,
                    "mainline_delay_s": delay, "ramp_delay_s": delay, "throughput_vph": 2000.0,
                    "overall_fuel_l_per_100km": 9.0, "overall_co2_g_per_km": 210.0, "collisions": 0,
                    "teleports": 0, "emergency_brakes": seed,
                }
            )  # fmt: skip
    return pd.DataFrame(rows)


def test_comparison_ranks_by_overall_delay_and_sums_the_counts() -> None:
    table = comparison_table(runs()).set_index("controller")
    assert list(table.index) == ["base", "virtual-platoon", "comc-oracle"]  # the strategies' order
    assert table.loc["virtual-platoon", "overall_delay_s"] == pytest.approx(5.0)
    assert table.loc["virtual-platoon", "rank"] == 1 and table.loc["base", "rank"] == 3
    assert table.loc["comc-oracle", "overall_vs_best_pct"] == pytest.approx(60.0)  # 8 against 5
    assert table.loc["base", "emergency_brakes"] == 3  # 1 + 2 over the seeds


def test_best_names_the_best_of_each_kind() -> None:
    best = best_table(comparison_table(runs())).iloc[0]
    assert best["best"] == "virtual-platoon" and best["best_overall_delay_s"] == pytest.approx(5.0)
    assert best["best_flow_level"] == "comc-oracle" and best["flow_level_delay_s"] == pytest.approx(8.0)
    assert best["best_per_vehicle"] == "virtual-platoon"


def test_the_script_names_a_folder_without_runs_and_marks_a_missing_reference(tmp_path: Path) -> None:
    script = load_script("strategies_results")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit, match="empty: no completed runs"):
        script.load_batches([tmp_path / "empty"])
    assert script.versus(12.0, 10.0) == "+20.0 %"
    assert script.versus(12.0, math.nan) == "-"  # a batch without virtual-platoon alone
