"""Full-length base runs (7200 s): the shape of Tables V - VI, not their values (run with -m slow)."""

from __future__ import annotations

from pathlib import Path

import pytest

from comc_sim.controllers import BaseController
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.runner import simulate

pytestmark = [pytest.mark.slow, pytest.mark.integration]


def test_base_delay_grows_from_1a_to_2c(tmp_path: Path) -> None:
    low = simulate(load_scenario("1A"), BaseController(), 1, tmp_path / "1A")
    high = simulate(load_scenario("2C"), BaseController(), 1, tmp_path / "2C")
    assert float(high["overall_delay_s"]) > 2 * float(low["overall_delay_s"])
    assert float(high["throughput_vph"]) > float(low["throughput_vph"])
    for result in (low, high):
        assert result["collisions"] == 0
        assert result["teleports"] == 0
        assert result["insertion_backlog"] == 0
