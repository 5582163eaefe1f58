"""Both per-vehicle strategies on the real SUMO and the real corridor: a short 2C run each."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.runner import simulate


@pytest.mark.parametrize("name", ["fifo-optimal", "virtual-platoon"])
def test_a_short_2c_run_merges_every_ramp_vehicle_safely(name: str, tmp_path: Path) -> None:
    scenario = load_scenario("2C").with_duration(400.0)
    summary = simulate(scenario, CONTROLLERS[name](scenario, 1), 1, tmp_path)
    assert summary["controller"] == name
    assert summary["collisions"] == 0 and summary["teleports"] == 0  # emergency brakes: docs/strategies.md
    sequence = pd.read_parquet(tmp_path / "sequence.parquet")
    ramp = sequence[sequence["stream"] == "ramp"]
    assert summary["sequenced"] == len(sequence) > 100  # both streams, for 400 s at 2300 veh/h
    reached = ramp.dropna(subset=["reached_mp_s"])
    merged, late = summary["sequence_merged"], summary["sequence_late_merges"]
    assert len(ramp) > 20 and merged + late >= len(reached) - 4  # the last few may still be merging
    assert late <= 0.3 * len(reached)  # handed back near the lane's end: SUMO merges them
    merged_x = ramp["merged_x_m"].dropna()
    assert (merged_x < 60.0).mean() > 0.25  # in their turn: many in the acceleration lane's first quarter
    assert json.loads((tmp_path / "summary.json").read_text())["sequenced"] == summary["sequenced"]
    if name == "fifo-optimal":  # crossing times in the order of the sequence, headways as assigned
        slots = sequence["slot_s"].to_numpy()
        assert (slots[1:] - slots[:-1] > 0).all()
