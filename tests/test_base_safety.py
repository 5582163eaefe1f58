"""scripts/base_safety.py on a real base run: every counted event is classed and placed on the corridor."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from comc_sim import run_scenario
from script_loader import load_script


@pytest.mark.integration
def test_every_emergency_brake_of_a_real_run_is_classed(tmp_path: Path) -> None:
    script = load_script("base_safety")
    run_dir = tmp_path / "batch" / "runs" / "2C-base-s1"
    run_scenario("2C", "base", seed=1, duration_s=900.0, out_dir=run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["emergency_brakes"] > 0  # 2C's base brakes once in its first 900 s of seed 1
    events = script.classify(script.complete_runs(tmp_path / "batch", "base"))
    brakes = events[events["kind"] == "emergency_brake"]
    assert len(brakes) == summary["emergency_brakes"]
    assert (events["kind"] == "collision").sum() == summary["collisions"]
    assert set(events["class"]) <= set(script.CLASSES)
    assert set(brakes["section"]) <= {"ramp", "acc_0", "acc_1", "main_up", "main_down", "junction"}
    text = script.report(tmp_path / "batch", "base", tmp_path / "base_safety.csv")
    n = summary["emergency_brakes"]
    assert f"emergency_brake: {n} classed / {n} in summary.json" in text
    assert (tmp_path / "base_safety.csv").is_file()
