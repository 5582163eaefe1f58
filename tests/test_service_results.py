"""The near-capacity service table: backlog share, the served mark and the change against the map's base."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.experiments.service_results import load_service_runs, service_table


def run_row(seed: int, margin: float, gap: bool, backlog: int, overall_s: float) -> dict[str, object]:
    return {
        "main_vph": 2200.0, "ramp_vph": 300.0, "service_margin": margin, "late_merge_gap": gap,
        "seed": seed, "margin_used": margin, "plan_n": 6.0, "plan_v_c_kmh": 94.4,
        "vehicles_demanded_ramp": 100, "insertion_backlog_ramp": backlog, "overall_delay_s": overall_s,
        "mainline_delay_s": 5.0, "ramp_delay_s": 90.0, "ramp_queue_at_end": 3, "cycles": 40,
        "collisions": 0, "teleports": 0, "emergency_brakes": seed == 2, "late_merge_gaps": 2 * gap,
        "cycles_aborted": 1, "merge_failures": 4,
    }  # fmt: skip


def test_backlog_share_served_mark_and_change_against_base() -> None:
    runs = pd.DataFrame(
        [run_row(1, 0.0, False, 9, 30.0), run_row(2, 0.0, False, 3, 20.0),
         run_row(1, 0.1, True, 2, 18.0), run_row(2, 0.1, True, 1, 22.0)]
    )  # fmt: skip
    base = pd.DataFrame({"main_vph": [2200.0], "ramp_vph": [300.0], "base_overall_delay_s": [200.0]})
    table = service_table(runs, base).set_index(["service_margin", "late_merge_gap"])
    plain, margined = table.loc[(0.0, False)], table.loc[(0.1, True)]
    assert plain["backlog_pct"] == pytest.approx(6.0) and not plain["served"]  # 12 of 200 waiting
    assert margined["backlog_pct"] == pytest.approx(1.5) and margined["served"]
    assert plain["overall_delay_s"] == pytest.approx(25.0)
    assert plain["change_overall_pct"] == pytest.approx(-87.5)
    assert plain["emergency_brakes"] == 1 and margined["late_merge_gaps"] == 4 and plain["seeds"] == 2


def test_runs_are_read_with_their_axes_and_plan(tmp_path: Path) -> None:
    run = tmp_path / "runs" / "near-capacity-x-comc-oracle-s301"
    run.mkdir(parents=True)
    axes = [["demand.main_vph", 2400.0], ["demand.ramp_vph", 300.0], ["comc.service_margin", 0.1],
            ["comc.late_merge_gap", True]]  # fmt: skip
    (run / "task.json").write_text(json.dumps({"seed": 301, "axes": axes}))
    summary = {"comc_active": True, "plan": {"n": 12, "v_c_kmh": 89.9}, "service_margin": 0.1, "cycles": 27}
    (run / "summary.json").write_text(json.dumps(summary))
    row = load_service_runs(tmp_path).iloc[0]
    cell = (row["main_vph"], row["ramp_vph"], row["service_margin"], row["late_merge_gap"])
    assert cell == (2400.0, 300.0, 0.1, True)
    assert (row["plan_n"], row["plan_v_c_kmh"], row["margin_used"], row["seed"]) == (12, 89.9, 0.1, 301)


def test_a_row_is_the_margin_asked_for_not_the_one_used(tmp_path: Path) -> None:
    for seed, asked in ((301, 0.0), (302, 0.1)):
        run = tmp_path / "runs" / f"cell-s{seed}-{asked}"
        run.mkdir(parents=True)
        axes = [["demand.main_vph", 2400.0], ["demand.ramp_vph", 400.0], ["comc.service_margin", asked]]
        (run / "task.json").write_text(json.dumps({"seed": seed, "axes": axes}))
        (run / "summary.json").write_text(json.dumps({"comc_active": False, "service_margin": 0.0}))
    runs = load_service_runs(tmp_path)
    assert sorted(runs["service_margin"]) == [0.0, 0.1] and list(runs["margin_used"]) == [0.0, 0.0]
