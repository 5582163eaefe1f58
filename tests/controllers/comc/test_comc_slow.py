"""CoMC's safety requirement at full length: six scenarios x 3 seeds x 7200 s (run with -m slow).

About 18 runs of 6-10 s each. The paper batch (results/paper, 10 seeds) is the wider check; this
is the one a change to the controller must pass before that batch is worth running.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.runner import simulate

pytestmark = [pytest.mark.slow, pytest.mark.integration]


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("name", ["1A", "1B", "1C", "2A", "2B", "2C"])
def test_comc_full_run_is_safe_and_merges_every_member(name: str, seed: int, tmp_path: Path) -> None:
    scenario = load_scenario(name)
    summary = simulate(scenario, CONTROLLERS["comc-oracle"](scenario, seed), seed, tmp_path)
    assert summary["comc_active"] is True
    assert summary["collisions"] == 0
    assert summary["teleports"] == 0
    assert summary["emergency_brakes"] == 0
    assert float(summary["arrival_error_s"]) < 1.0
    cycles = pd.read_parquet(tmp_path / "cycles.parquet")
    done = cycles[cycles["phase"] == "finished"]
    positions = [x for row in done["merge_positions_m"] for x in row.split(",")]
    acc_lane_m = scenario.network.acc_lane_m
    assert positions and all(0.0 <= float(x) <= acc_lane_m for x in positions)  # all on the acceleration lane
