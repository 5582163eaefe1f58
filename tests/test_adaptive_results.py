"""The adaptive results' helpers on small hand-made run folders."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.corridor.demand import arrivals
from comc_sim.corridor.scenario import load_scenario
from comc_sim.experiments.adaptive_results import (
    brakes_by_mode,
    follow_times,
    mae_pct,
    ramp_service,
    window_errors,
)


def trace(rows: list[dict[str, object]]) -> pd.DataFrame:
    return pd.DataFrame(rows)


def test_window_errors_count_the_demanded_vehicles_of_each_window(tmp_path: Path) -> None:
    rows = [
        {"t_s": 600.5, "main_est_vph": 1800.0, "ramp_est_vph": 480.0, "main_demand_vph": 1800.0,
         "ramp_demand_vph": 500.0, "mode": "active"},
        {"t_s": 900.5, "main_est_vph": 1620.0, "ramp_est_vph": 550.0, "main_demand_vph": 1800.0,
         "ramp_demand_vph": 500.0, "mode": "active"},
    ]  # fmt: skip
    trace(rows).to_parquet(tmp_path / "plan_trace.parquet")
    errors = window_errors(tmp_path, "2C", 1)
    assert errors["t_s"].tolist() == [600.0, 900.0]
    demand = arrivals(load_scenario("2C").with_duration(901.5), 1)
    ramp = sum(a.stream == "ramp" and 599.0 <= a.depart_s < 899.0 for a in demand)
    assert errors["ramp_counted_vph"].iloc[1] == ramp * 12.0
    assert mae_pct(errors, "main", "nominal") == pytest.approx((0.0 + 10.0) / 2)
    assert mae_pct(errors, "ramp", "nominal") == pytest.approx((4.0 + 10.0) / 2)


def test_follow_times_measure_from_the_step_to_the_first_input_within_tolerance() -> None:
    t = trace([{"t_s": 2400.5 + 60 * k, "plan_ramp_vph": v} for k, v in enumerate([300, 300, 350, 460, 500])])
    assert follow_times(t, "ramp", [(2400.0, 500.0)], tol=0.15) == [pytest.approx(180.5)]
    assert math.isinf(follow_times(t, "ramp", [(2400.0, 800.0)], tol=0.15)[0])


def test_emergency_brakes_are_attributed_to_the_mode_in_force(tmp_path: Path) -> None:
    trace([{"t_s": 180.5, "mode": "inactive"}, {"t_s": 240.5, "mode": "active"}]).to_parquet(
        tmp_path / "plan_trace.parquet"
    )
    (tmp_path / "sumo.log").write_text(
        "Warning: Vehicle 'a' performs emergency braking on lane 'acc_1' with decel=9.00, time=100.00.\n"
        "Warning: Vehicle 'b' performs emergency braking on lane 'acc_1' with decel=9.00, time=300.00.\n"
        "Warning: Vehicle 'c' performs emergency braking on lane 'acc_1' with decel=9.00, time=310.00.\n"
    )
    assert brakes_by_mode(tmp_path) == {"inactive": 1, "active": 2}


def test_ramp_service_is_the_largest_share_left_waiting_and_nan_where_unmeasured() -> None:
    runs = pd.DataFrame({"insertion_backlog_ramp": [0, 25, 1], "vehicles_demanded_ramp": [1000, 1000, 500]})
    assert ramp_service(runs)["ramp_backlog_max_pct"] == pytest.approx(2.5)
    assert math.isnan(ramp_service(pd.DataFrame({"overall_delay_s": [1.0]}))["ramp_backlog_max_pct"])
