"""The service margin on the real SUMO: comc-oracle runs the plan for 10 % more ramp demand than arrives."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.corridor.scenario import load_scenario
from comc_sim.planner.inputs import mps_to_kmh
from comc_sim.planner.model import plan_for
from comc_sim.sim.runner import simulate

pytestmark = pytest.mark.integration


def test_the_margined_plan_is_the_one_executed(tmp_path: Path) -> None:
    sc = load_scenario("near-capacity", overrides=[("comc.service_margin", 0.1)]).with_duration(400.0)
    summary = simulate(sc, CONTROLLERS["comc-oracle"](sc, 301), 301, tmp_path)
    margined = plan_for(sc.planner_params(), 2200.0, 330.0)
    assert summary["service_margin"] == 0.1 and summary["plan"]["n"] == margined.n == 8  # type: ignore[index]
    cycles = pd.read_parquet(tmp_path / "cycles.parquet")
    done = cycles[cycles["phase"] == "finished"]
    assert len(done) >= 2 and (done["planned_n"] == 8).all()
    assert (done["planned_v_c_kmh"] - mps_to_kmh(margined.v_c_mps)).abs().max() < 1e-9
    assert summary["collisions"] == summary["teleports"] == summary["emergency_brakes"] == 0
