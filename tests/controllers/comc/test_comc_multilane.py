"""CoMC on a two-lane freeway, on the real SUMO: the protected gap, courtesy changes, the merge, safety."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.lanes import changes_into_gaps, cycle_windows, followers_moved_left
from comc_sim.sim.runner import simulate

pytestmark = pytest.mark.integration

HORIZON_S = 900.0
"""About a dozen 2L-2C cycles with courtesy changes (I = 65 s), seven without (n = 15), once filled."""


@pytest.fixture(scope="module", params=[True, False], ids=["courtesy", "no-courtesy"])
def run_2l(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> tuple[dict[str, object], Path]:
    out = tmp_path_factory.mktemp("comc-2l")
    sc = load_scenario("2L-2C", overrides=[("comc.courtesy", request.param)]).with_duration(HORIZON_S)
    summary = simulate(sc, CONTROLLERS["comc-oracle"](sc, 1), 1, out)
    return dict(summary), out


def test_two_lane_comc_is_safe_and_merges_every_member(run_2l: tuple[dict[str, object], Path]) -> None:
    summary, out = run_2l
    assert (summary["collisions"], summary["teleports"], summary["emergency_brakes"]) == (0, 0, 0)
    assert int(str(summary["cycles"])) >= 5
    cycles = pd.read_parquet(out / "cycles.parquet")
    finished = cycles[cycles["phase"] == "finished"]
    merged = [float(x) for xs in finished["merge_positions_m"] for x in str(xs).split(",")]
    assert merged and all(0.0 <= x <= 240.0 for x in merged)  # on the acceleration lane
    # into the created gap: all but at most one in 50 (a member that misses it merges late, counted)
    assert int(str(summary["merge_failures"])) <= len(merged) / 50


def test_the_gap_stays_free_of_left_lane_vehicles_while_protected(
    run_2l: tuple[dict[str, object], Path],
) -> None:
    """The controller's own count, and SUMO's record of every lane change checked against F's trajectory."""
    summary, out = run_2l
    assert summary["gap_intrusions"] == 0
    assert int(str(summary["gap_held_vehicles"])) > 0  # there were lane-1 vehicles beside the gaps
    changes = pd.read_parquet(out / "lane_changes.parquet")
    d_prime = load_scenario("2L-2C").planner_params().d_prime
    trajectories, cycles = (
        pd.read_parquet(out / "trajectories.parquet"),
        pd.read_parquet(out / "cycles.parquet"),
    )
    windows = cycle_windows(trajectories, cycles, d_prime)
    assert len(windows) >= int(str(summary["cycles"])) - 1  # all but one still under way at the end
    into = changes_into_gaps(changes, windows, d_prime)
    assert into.empty, into
    # the check can see such a change: keep-right changes into the merge lane happen all the time
    assert ((changes["from_lane"] == 1) & (changes["to_lane"] == 0)).sum() > 50


def test_courtesy_changes_happen_in_the_zone_at_about_the_plan_rate(
    run_2l: tuple[dict[str, object], Path],
) -> None:
    summary, out = run_2l
    changes = pd.read_parquet(out / "lane_changes.parquet")
    commanded = changes[(changes["stream"] == "main") & changes["reason"].str.contains("traci")]
    if summary["courtesy_planned_vph"] == 0:
        assert summary["courtesy_asked"] == 0 and commanded.empty
        return
    lo, hi = float(str(summary["courtesy_zone_from_m"])), float(str(summary["courtesy_zone_to_m"]))
    assert len(commanded) == summary["courtesy_moved"]
    assert commanded["x_m"].between(lo, hi).all()
    assert (commanded["from_lane"] == 0).all() and (commanded["to_lane"] == 1).all()
    planned = float(str(summary["courtesy_planned_vph"]))
    # asked at the plan's rate (a request given up is asked again), carried out where lane 1 has room
    assert int(str(summary["courtesy_asked"])) >= planned * HORIZON_S / 3600 * 0.9
    assert 0.4 * planned <= float(str(summary["courtesy_moved_vph"])) <= 1.05 * planned


def test_two_lane_summary_is_written(run_2l: tuple[dict[str, object], Path]) -> None:
    _, out = run_2l
    written = json.loads((out / "summary.json").read_text())
    assert written["comc_main_lanes"] == 2 and written["main_lanes"] == 2


def test_merge_lane_followers_moving_left_during_a_cycle_are_counted(
    run_2l: tuple[dict[str, object], Path],
) -> None:
    _, out = run_2l
    changes = pd.read_parquet(out / "lane_changes.parquet")
    d_prime = load_scenario("2L-2C").planner_params().d_prime
    windows = cycle_windows(
        pd.read_parquet(out / "trajectories.parquet"), pd.read_parquet(out / "cycles.parquet"), d_prime
    )
    moved = followers_moved_left(changes, windows)
    assert len(moved) > 0  # F's slowdown makes some followers overtake
    assert ((moved["x_m"] < moved["facilitator_x_m"]) & (moved["x_m"] > moved["facilitator_x_m"] - 500)).all()
    assert not set(moved["veh"]) & set(changes.loc[changes["reason"].str.contains("traci"), "veh"])
