"""A run whose SUMO stopped before the horizon is refused, not read as a whole run."""

from __future__ import annotations

from pathlib import Path

import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.records import STATISTICS, StoppedEarlyError, check_horizon, read_run, read_statistics
from comc_sim.sim.runner import simulate

pytestmark = pytest.mark.integration


def test_the_horizon_check() -> None:
    check_horizon(3600.0, 3600.0, 0.1, Path("run"))  # reached
    check_horizon(3599.97, 3600.0, 0.1, Path("run"))  # within half a step
    check_horizon(float("nan"), 3600.0, 0.1, Path("run"))  # an output without the end time: not judged
    with pytest.raises(StoppedEarlyError, match=r"run: SUMO stopped at 2667\.00 s of the 3600\.00 s horizon"):
        check_horizon(2667.0, 3600.0, 0.1, Path("run"))


def test_a_run_interrupted_part_way_is_refused_when_read(tmp_path: Path) -> None:
    sc = load_scenario("1A").with_duration(60.0)
    simulate(sc, CONTROLLERS["base"](sc, 1), 1, tmp_path)
    stats = tmp_path / STATISTICS
    assert read_statistics(stats)["sumo_end_s"] == 60.0
    # what SUMO writes when a signal ends it at 41 s ("Simulation ended at time: 41.00. Reason: Interrupted.")
    stopped = stats.read_text().replace('end="60.00" duration="60.00"', 'end="41.00" duration="41.00"')
    stats.write_text(stopped)
    with pytest.raises(StoppedEarlyError, match=r"SUMO stopped at 41\.00 s of the 60\.00 s horizon"):
        read_run(tmp_path, sc, 1, "1.28.0", 1.0)
