"""Whether a colliding vehicle was under control: the command log, and a real rear-end collision."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from comc_sim.controllers.base import NO_NEEDS, Facade
from comc_sim.corridor.demand import Arrival
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.command_log import (
    HANDED_BACK,
    NEVER,
    UNDER_CONTROL,
    CollisionControl,
    Commanded,
    CommandLog,
    near_control,
)
from comc_sim.sim.runner import simulate


def test_a_vehicle_is_under_control_while_any_command_is_in_force() -> None:
    log = CommandLog()
    assert log.state("a", 5.0) == (NEVER, "", pytest.approx(math.nan, nan_ok=True))
    log.note("a", 10.0, "set_speed", speed=True)
    log.note("a", 11.0, "set_lane_changes", own_lane_changes=False)
    log.note("a", 12.0, "set_speed", speed=False)  # the speed is given back, the lane changes are not
    assert log.state("a", 13.0)[0] == f"{UNDER_CONTROL}: lane changes"
    log.note("a", 14.0, "set_lane_changes", own_lane_changes=True)
    assert log.state("a", 20.0) == (HANDED_BACK, "set_lane_changes", 6.0)
    log.note("b", 30.0, "slow_down", timed_speed_s=5.0)  # timed: in force to its end, then free
    assert log.state("b", 34.0)[0] == f"{UNDER_CONTROL}: timed"
    assert log.state("b", 47.0) == (HANDED_BACK, "slow_down", 12.0)
    log.note("c", 1.0, "set_safe_speed", own_speed_mode=True)  # a give-back to a vehicle never held
    assert log.state("c", 2.0)[0] == NEVER and not log.knows("c") and log.knows("b")
    # one speed timeline, as SUMO's: a slowDown replaces a setSpeed, a setSpeed(-1) ends a slowDown
    log.note("d", 0.0, "set_speed", speed=True)
    log.note("d", 1.0, "slow_down", timed_speed_s=4.0)
    assert log.state("d", 9.0) == (HANDED_BACK, "slow_down", 4.0)
    log.note("e", 0.0, "set_acceleration", timed_speed_s=30.0)
    log.note("e", 2.0, "set_speed", speed=False)
    assert log.state("e", 3.0) == (HANDED_BACK, "set_speed", 1.0)
    # a lane-change request that ran out before a later give-back: handed back when it ran out
    log.note("f", 0.0, "change_lane", timed_lane_s=5.0)
    log.note("f", 20.0, "set_lane_changes", own_lane_changes=True)
    assert log.state("f", 25.0) == (HANDED_BACK, "set_lane_changes", 20.0)
    assert near_control(f"{UNDER_CONTROL}: speed", math.nan) and near_control(HANDED_BACK, 10.0)
    assert not near_control(HANDED_BACK, 10.5) and not near_control(NEVER, math.nan)


def test_a_pair_in_contact_over_several_steps_is_kept_once() -> None:
    log, kept = CommandLog(), CollisionControl()
    log.note("f", 0.0, "set_speed", speed=True)
    kept.add(log, 5.0, "f", "g", "collision")
    kept.add(log, 5.1, "f", "g", "collision")
    table = kept.frame()
    assert len(table) == 1 and bool(table["near_control"].iloc[0])
    row = table.iloc[0]
    assert row["victim_state"] == NEVER and row["collider_state"] == f"{UNDER_CONTROL}: speed"


class RearEnd:
    """Stops the leader and drives its follower into it without the safe speed, then lets both go."""

    name = "rear-end-probe"
    decision_period_s = 0.1
    needs = NO_NEEDS

    def start(self, sim: Facade) -> None:
        pass

    def step(self, sim: Facade) -> None:
        now = sim.time_s()
        if 20.0 <= now < 20.05:
            sim.set_speed("main.0", 0.0)
            sim.set_safe_speed("main.1", False)
            sim.set_speed("main.1", 30.0)
        if 60.0 <= now < 60.05:
            for veh in ("main.0", "main.1"):
                sim.set_speed(veh, None)
                sim.set_safe_speed(veh, True)

    def summary(self) -> dict[str, object]:
        return {}

    def tables(self) -> dict[str, pd.DataFrame]:
        return {}


@pytest.mark.integration
def test_a_collision_between_commanded_vehicles_is_counted_near_control(tmp_path: Path) -> None:
    sc = load_scenario("1A").with_duration(90.0)
    demand = [Arrival("main.0", "main", 0.0), Arrival("main.1", "main", 4.0)]
    probe: Any = RearEnd()
    summary = simulate(sc, probe, 1, tmp_path, arrivals=demand)
    table = pd.read_csv(tmp_path / "collision_control.csv")
    assert summary["collisions"] == 1 and summary["collisions_near_control"] == 1 == len(table)
    row = table.iloc[0]
    assert (row["collider"], row["victim"]) == ("main.1", "main.0") and 20.0 < row["time_s"] < 60.0
    assert row["collider_state"] == f"{UNDER_CONTROL}: speed+speed mode"
    assert row["victim_state"] == f"{UNDER_CONTROL}: speed" and row["collider_last_command"] == "set_speed"


@pytest.mark.integration
def test_the_sweeps_safety_script_classes_each_pair_by_its_command_states(tmp_path: Path) -> None:
    from script_loader import load_script

    run = tmp_path / "batch" / "runs" / "2B-cav_share=0.8-comc-oracle-s1"
    demand = [Arrival("main.0", "main", 0.0), Arrival("main.1", "main", 4.0, cav=False)]
    probe: Any = RearEnd()
    simulate(load_scenario("1A").with_duration(90.0), probe, 1, run, arrivals=demand)
    script = load_script("mixed_safety")
    script.main(tmp_path / "batch")
    totals = pd.read_csv(tmp_path / "batch" / "mixed_safety.csv")
    assert totals[["runs", "collisions", "near_control", "under_control", "both_cav"]].values.tolist() == [
        [1, 1, 1, 1, 0]  # main.1 is human-driven: not a pair of CAVs
    ]
    pairs = pd.read_csv(tmp_path / "batch" / "mixed_collisions.csv")
    assert pairs["collider"].tolist() == ["main.1"] and pairs["run"].tolist() == [run.name]


def test_in_force_is_whether_holds_names_something() -> None:
    """``in_force`` repeats ``holds``'s conditions without building its string: the two agree everywhere."""
    flags = itertools.product((False, True), (False, True), (True, False), (True, False))
    for (speed, held, own_mode, own_lanes), (speed_until, lane_until) in itertools.product(
        flags, itertools.product((-math.inf, 5.0, 20.0), (-math.inf, 5.0, 20.0))
    ):
        rec = Commanded(speed=speed, held=held, own_speed_mode=own_mode, own_lane_changes=own_lanes,
                        speed_until_s=speed_until, lane_until_s=lane_until)  # fmt: skip
        assert rec.in_force(10.0) == bool(rec.holds(10.0))
