"""Adaptive CoMC's off mode: the gate on CoMC's appointing, and a peak run with virtual-platoon off."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any, cast

import pandas as pd
import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.adaptive.off_mode import OffMode
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.runner import simulate


def test_comc_appoints_only_once_the_strategy_is_done() -> None:
    strategy = SimpleNamespace(idle=False)
    off = OffMode(cast(Any, strategy))
    comc = cast(Any, SimpleNamespace(appointing=True))
    assert off.gate(comc) is False and off.waits == 1
    strategy.idle = True
    assert off.gate(comc) is True
    comc.appointing = False  # CoMC itself not appointing (a re-plan, a hand-back): no wait counted
    strategy.idle = False
    assert off.gate(comc) is False and off.waits == 1


@pytest.mark.slow
def test_into_the_peak_the_strategy_hands_over_to_comc_safely(tmp_path: Path) -> None:
    """The peak's seed 3 to 30 minutes into the peak demand, virtual-platoon merging while CoMC is off.

    The rule compares CoMC with uncontrolled merging (against virtual-platoon CoMC never switches on).
    """
    keys = [("adaptive.off_mode", "virtual-platoon"), ("adaptive.compare_with", "base")]
    sc = load_scenario("peak", overrides=keys).with_duration(5400.0)
    summary = simulate(sc, CONTROLLERS["comc"](sc, 3), 3, tmp_path)
    assert summary["off_mode"] == "virtual-platoon" and summary["comc_active"] is True
    assert summary["collisions"] == 0 and summary["teleports"] == 0 and summary["emergency_brakes"] == 0
    trace = pd.read_parquet(tmp_path / "plan_trace.parquet")
    on_s = float(trace[trace["mode"] == "active"]["t_s"].iloc[0])
    sequence = pd.read_parquet(tmp_path / "sequence.parquet")
    # nobody joins the sequence once CoMC runs (the trace's row is up to one re-plan period late)
    assert sequence["entered_s"].max() < on_s + 1.0
    assert sequence["released_s"].max() < on_s + 120.0  # its vehicles merged and handed back soon after
