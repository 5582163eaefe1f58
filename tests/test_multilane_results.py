"""The multi-lane results tables and figure, on made-up run rows (the batches are scripts, not tests)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.experiments.multilane_results import (
    ADAPTIVE_ON,
    BATCHES,
    NO_COURTESY,
    change_table,
    comparison_table,
    load_variants,
    one_lane_scenario,
    while_on,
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


def test_batches_are_read_with_their_controllers_renamed_and_a_missing_one_skipped(tmp_path: Path) -> None:
    for batch, controller in (("multilane", "base"), ("multilane-adaptive-on", "comc")):
        run = tmp_path / batch / "runs" / f"2L-2C-{controller}-s1"
        run.mkdir(parents=True)
        (run / "summary.json").write_text(json.dumps({"scenario": "2L-2C", "overall_delay_s": 5.0, **SAFE}))
        task = {"scenario": "2L-2C", "controller": controller, "seed": 1}
        (run / "task.json").write_text(json.dumps(task))
    found = load_variants([(tmp_path / name, rename) for name, rename in BATCHES], em_after_mp_m=300.0)
    assert sorted(found["controller"]) == sorted([ADAPTIVE_ON, "base"])
    assert found["sumo_gap_intrusions"].isna().all()  # no cycles table: nothing to check


def test_an_adaptive_run_s_unsafe_events_are_split_by_whether_comc_was_on(tmp_path: Path) -> None:
    trace = pd.DataFrame({"t_s": [180.5, 240.5, 300.5], "mode": ["inactive", "active", "handing_back"]})
    trace.to_parquet(tmp_path / "plan_trace.parquet")
    brake = "Warning: Vehicle 'main.{}' performs emergency braking on lane 'acc_1', time={}.\n"
    log = [brake.format(k, t) for k, t in ((1, "100.0"), (2, "200.0"), (3, "320.0"))]  # off, off, back
    (tmp_path / "sumo.log").write_text("".join(log))
    pd.DataFrame({"collider": ["a", "b"], "victim": ["c", "d"], "time_s": [170.0, 250.0]}).to_csv(
        tmp_path / "collisions.csv", index=False
    )
    assert while_on(tmp_path) == {"collisions_comc_on": 1.0, "emergency_brakes_comc_on": 1.0}
    (tmp_path / "plan_trace.parquet").unlink()
    assert math.isnan(while_on(tmp_path)["emergency_brakes_comc_on"])  # not an adaptive run
