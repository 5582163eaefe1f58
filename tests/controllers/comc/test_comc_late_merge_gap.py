"""The late-merge gap on the real SUMO: near capacity, a cycle that meets late mergers makes its gap for them.

At 2200 + 400 veh/h (seed 303) the second platoon's last six members miss their gap and wait at the
acceleration lane's end; one finds a gap of its own. With ``[comc] late_merge_gap`` the next cycle
is not called off: its F slows to v_C as planned, nobody is released, and the late mergers change
into its gap.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.runner import simulate

pytestmark = pytest.mark.integration

HORIZON_S = 460.0
"""The third cycle's F passes the acceleration lane's end at about 432 s."""


def run(out: Path, late_merge_gap: bool) -> tuple[dict[str, object], pd.DataFrame, pd.DataFrame]:
    sc = load_scenario(
        "near-capacity",
        overrides=[("demand.ramp_vph", 400.0), ("comc.late_merge_gap", late_merge_gap)],
    ).with_duration(HORIZON_S)
    summary = simulate(sc, CONTROLLERS["comc-oracle"](sc, 303), 303, out)
    return summary, pd.read_parquet(out / "cycles.parquet"), pd.read_parquet(out / "trajectories.parquet")


def passes_s(traj: pd.DataFrame, veh: str, x_m: float) -> float:
    """When ``veh`` first reached ``x_m`` (s; from the trajectories' samples)."""
    at = traj[(traj["veh"] == veh) & (traj["x_m"] >= x_m)]
    return float(at["time_s"].min())


def on_through_lane_s(traj: pd.DataFrame, veh: str) -> float:
    """When ``veh`` was first seen on the through lane (s): lane 1 beside the acceleration lane, or after."""
    own = traj[traj["veh"] == veh]
    through = own[(own["edge"] == "main_down") | ((own["edge"] == "acc") & (own["lane_index"] == 1))]
    return float(through["time_s"].min())


def test_the_late_mergers_take_the_next_cycles_gap_safely(tmp_path: Path) -> None:
    summary, cycles, traj = run(tmp_path / "gap", late_merge_gap=True)
    assert summary["collisions"] == summary["teleports"] == summary["emergency_brakes"] == 0
    assert summary["late_merge_gaps"] == summary["late_merge_call_offs"] >= 1
    missed = cycles[cycles["merge_failures"] > 0].iloc[0]
    gap = cycles[cycles["late_merge_gap"]].iloc[0]
    assert gap["cycle"] == missed["cycle"] + 1 and gap["platoon_size"] == 0 and gap["phase"] == "finished"
    f = str(gap["facilitator"])
    leader = f"main.{int(f.split('.')[1]) - 1}"  # one lane, no overtaking: F's leader departed just before it
    end_m = 200.0  # the late mergers' stops are near the lane's end (240 m)
    opens_s, closes_s = passes_s(traj, leader, end_m), passes_s(traj, f, end_m)
    missed_members = str(missed["failed_members"]).split(",")
    waiting = [veh for veh in missed_members if on_through_lane_s(traj, veh) > gap["release_s"]]
    assert len(waiting) >= 3  # (one found a gap of its own before)
    for veh in waiting:  # still waiting when F passed SC: into the gap ahead of F
        assert opens_s < on_through_lane_s(traj, veh) < closes_s, veh


def test_without_it_the_cycle_is_called_off(tmp_path: Path) -> None:
    summary, cycles, _ = run(tmp_path / "off", late_merge_gap=False)
    assert summary["late_merge_gaps"] == 0 and summary["late_merge_call_offs"] >= 1
    assert not cycles["late_merge_gap"].any()
    assert (cycles["phase"] == "aborted").any()
