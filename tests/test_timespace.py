"""Edie's generalised speeds on a time-space grid, against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from comc_sim.corridor.network import ACC, MAIN_DOWN, MAIN_UP, RAMP
from comc_sim.sim.timespace import Grid, edie_cells, mainline_samples, speed_grid

PERIOD_S = 4.0


def samples(rows: list[tuple[str, float, float]]) -> pd.DataFrame:
    """(vehicle, time s, x m) samples on the mainline."""
    return pd.DataFrame(
        {
            "veh": [r[0] for r in rows],
            "time_s": [r[1] for r in rows],
            "x_m": [r[2] for r in rows],
            "edge": MAIN_UP,
            "lane_index": 0,
        }
    )


@pytest.fixture
def cells() -> pd.DataFrame:
    """Two 10 s x 50 m cells in each direction; hand-computed below."""
    traj = samples(
        [
            ("a", 0.0, 0.0),  # 10 m/s: crosses x = 50 m at t = 5 s
            ("a", 4.0, 40.0),
            ("a", 8.0, 80.0),
            ("b", 8.0, 60.0),  # 2.5 m/s: crosses t = 10 s at x = 65 m
            ("b", 12.0, 70.0),
            ("c", 0.0, 10.0),  # samples 10 s apart (> 1.5 periods): never joined
            ("c", 10.0, 20.0),
        ]
    )
    return edie_cells(traj, Grid.regular(0.0, 20.0, 0.0, 100.0, 10.0, 50.0), PERIOD_S)


def cell(cells: pd.DataFrame, t0: float, x0: float) -> pd.Series:
    return cells[(cells["t0_s"] == t0) & (cells["x0_m"] == x0)].iloc[0]


def test_a_vehicle_crossing_a_space_boundary_counts_in_both_cells(cells: pd.DataFrame) -> None:
    first = cell(cells, 0.0, 0.0)
    assert (first["distance_m"], first["time_s"]) == pytest.approx((50.0, 5.0))  # a, t = 0..5 s
    assert first["speed_mps"] == pytest.approx(10.0)
    second = cell(cells, 0.0, 50.0)
    # a from t = 5 to 8 s (30 m), b from t = 8 to 10 s (5 m): Edie speed 35 m / 5 s
    assert (second["distance_m"], second["time_s"]) == pytest.approx((35.0, 5.0))
    assert second["speed_mps"] == pytest.approx(7.0)
    assert second["density_vpm"] == pytest.approx(5.0 / (10.0 * 50.0))


def test_a_vehicle_crossing_a_time_boundary_counts_in_both_cells(cells: pd.DataFrame) -> None:
    later = cell(cells, 10.0, 50.0)
    assert (later["distance_m"], later["time_s"]) == pytest.approx((5.0, 2.0))  # b, t = 10..12 s
    assert later["speed_mps"] == pytest.approx(2.5)
    assert math.isnan(cell(cells, 10.0, 0.0)["speed_mps"])  # nobody there


def test_totals_are_conserved(cells: pd.DataFrame) -> None:
    assert cells["distance_m"].sum() == pytest.approx(80.0 + 10.0)  # a 80 m, b 10 m; c not joined
    assert cells["time_s"].sum() == pytest.approx(8.0 + 4.0)


def test_bins_start_at_the_runs_start_whatever_the_first_sample() -> None:
    traj = samples([("a", 1.0, -1000.0), ("a", 2.0, -967.0)])  # the run records from t = 1 s
    grid = Grid.regular(0.0, 7200.0, -1500.0, 500.0, 30.0, 50.0)
    t_edges, x_edges, speed = speed_grid(edie_cells(traj, grid, 1.0))
    assert t_edges[0] == 0.0 and t_edges[1] == 30.0 and t_edges[-1] == 7200.0
    assert x_edges[0] == -1500.0 and x_edges[-1] == 500.0
    assert speed.shape == (40, 240)
    row = int(np.searchsorted(x_edges, -1000.0, side="right")) - 1
    assert speed[row, 0] == pytest.approx(33.0)


def test_a_last_cell_may_be_shorter() -> None:
    grid = Grid.regular(0.0, 100.0, 0.0, 120.0, 30.0, 50.0)
    assert list(grid.time_edges_s) == [0.0, 30.0, 60.0, 90.0, 100.0]
    assert list(grid.x_edges_m) == [0.0, 50.0, 100.0, 120.0]


def test_only_the_through_lane_is_the_mainline() -> None:
    traj = pd.DataFrame(
        {
            "veh": ["m", "r", "acc0", "acc1", "d"],
            "time_s": 1.0,
            "x_m": [-10.0, -20.0, 10.0, 10.0, 300.0],
            "edge": [MAIN_UP, RAMP, ACC, ACC, MAIN_DOWN],
            "lane_index": [0, 0, 0, 1, 0],
        }
    )
    assert list(mainline_samples(traj)["veh"]) == ["m", "acc1", "d"]
