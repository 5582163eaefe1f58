"""The TraCI path (what ``comc run --gui`` drives) gives the same run as libsumo, headless with ``sumo``."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim import runner as sim
from comc_sim.sim.runner import Backend, simulate

pytestmark = pytest.mark.integration


def test_traci_and_libsumo_runs_of_2c_comc_are_identical(tmp_path: Path) -> None:
    scenario = load_scenario("2C").with_duration(900.0)
    summaries = {}
    for backend in (Backend.LIBSUMO, Backend.TRACI):
        controller = CONTROLLERS["comc-oracle"](scenario, 1)
        summary = simulate(scenario, controller, 1, tmp_path / backend.value, backend=backend)
        summaries[backend] = {k: v for k, v in summary.items() if k != "wall_s"}
    assert summaries[Backend.LIBSUMO]["cycles"] > 0  # the controller did act
    assert summaries[Backend.TRACI] == summaries[Backend.LIBSUMO]
    for table in ("vehicles", "cycles", "trajectories"):
        pd.testing.assert_frame_equal(
            pd.read_parquet(tmp_path / "traci" / f"{table}.parquet"),
            pd.read_parquet(tmp_path / "libsumo" / f"{table}.parquet"),
        )


@pytest.mark.skipif(
    not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")), reason="sumo-gui needs a display"
)
def test_the_gui_run_is_the_same_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sim, "GUI_DELAY_MS", 0.0)  # no pause per step: nobody is watching
    scenario = load_scenario("2C").with_duration(300.0)
    summaries = {}
    for backend in (Backend.LIBSUMO, Backend.GUI):
        controller = CONTROLLERS["comc-oracle"](scenario, 1)
        summary = simulate(scenario, controller, 1, tmp_path / backend.value, backend=backend)
        summaries[backend] = {k: v for k, v in summary.items() if k != "wall_s"}
    assert summaries[Backend.GUI] == summaries[Backend.LIBSUMO]
