"""Mixed CAV/HDV traffic: who is human-driven, their vType, and what CoMC does with them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from comc_sim.controllers import CONTROLLERS
from comc_sim.controllers.base import LaneChanges
from comc_sim.controllers.comc import CoMCController
from comc_sim.corridor.demand import arrivals, routes_xml
from comc_sim.corridor.scenario import load_scenario
from comc_sim.planner.inputs import default_params
from comc_sim.planner.model import plan_for
from comc_sim.sim.runner import simulate
from fake_facade import FakeFacade

PARAMS = default_params()
PLAN = plan_for(PARAMS, 1600, 300)  # 1A: n = 4


ANY_SHARE = (("comc.min_cav_share", 0.0),)
"""CoMC at any CAV share (by default the base case below 100 %), to test its mixed-traffic rules."""


def test_the_cav_share_leaves_the_arrivals_unchanged() -> None:
    sc = load_scenario("2C").with_duration(3600.0)
    full = arrivals(sc, 5)
    half = arrivals(sc.with_cav_share(0.5), 5)
    assert [(a.veh_id, a.depart_s) for a in full] == [(a.veh_id, a.depart_s) for a in half]
    assert all(a.cav for a in full)
    cavs = sum(a.cav for a in half)
    sd = (len(half) * 0.25) ** 0.5
    assert abs(cavs - 0.5 * len(half)) < 4 * sd  # binomial, within 4 sigma


def test_humans_get_their_own_vtype_only_when_there_are_any() -> None:
    sc = load_scenario("2C").with_duration(600.0)
    geometry = sc.network
    assert "_hdv" not in routes_xml(sc, geometry, arrivals(sc, 1))
    mixed = sc.with_cav_share(0.3)
    xml = routes_xml(mixed, geometry, arrivals(mixed, 1))
    hdv = next(line for line in xml.splitlines() if 'id="main_hdv"' in line)
    assert 'cc1="1.3"' in hdv and 'speedDev="0.1"' in hdv
    assert f'lcCooperative="{mixed.lane_change.lc_cooperative}"' in hdv  # the scenario's lane changing
    assert 'type="ramp_hdv"' in xml and 'type="main"' in xml


def test_a_human_at_the_queue_head_is_let_go_alone_and_only_cavs_facilitate() -> None:
    sim, ctl = FakeFacade(), CoMCController(PLAN, PARAMS, 7)
    for i in range(6):
        sim.add(f"ramp.{i}", "ramp", -PLAN.wait_position_m - 60.0 - 150.0 * i)
    sim.hdvs |= {"ramp.0", "ramp.3", "main.0", "main.1"}
    sim.add_mainline(30, -1500.0)
    ctl.start(sim)
    sim.advance(ctl, 200.0)
    assert ctl.summary()["humans_released"] == 1
    assert sim.fleet.get("ramp.0") is None or sim.fleet["ramp.0"].lane_changes is LaneChanges.DEFAULT
    released = [c for c in ctl.cycles if c.members]
    assert released, "the CAVs behind the human formed a platoon"
    members = [m for c in released for m in c.members]
    assert "ramp.0" not in {m.veh for m in members}
    assert members[0].veh == "ramp.1" and not members[0].self_driving  # a CAV leads
    assert all(c.facilitator not in sim.hdvs for c in ctl.cycles)
    # from the human-driven ramp.3 on, the platoon drives itself
    first = released[0].members
    assert [m.self_driving for m in first] == [m.index >= 2 for m in first]


@pytest.mark.integration
def test_comc_at_half_penetration_on_the_real_sumo(tmp_path: Path) -> None:
    """2C, 900 s, half the vehicles human-driven: CAV leaders and F; no collision among the CAVs."""
    sc = load_scenario("2C", overrides=ANY_SHARE).with_duration(900.0).with_cav_share(0.5)
    summary = simulate(sc, CONTROLLERS["comc-oracle"](sc, 2), 2, tmp_path)
    demand = arrivals(sc, 2)
    humans = {a.veh_id for a in demand if not a.cav}
    assert summary["realised_cav_share"] == pytest.approx(1 - len(humans) / len(demand))
    cycles = pd.read_parquet(tmp_path / "cycles.parquet")
    assert len(cycles) >= 3 and int(summary["humans_released"]) > 0
    assert not set(cycles["facilitator"]) & humans
    members = {m for row in cycles["members"] if row for m in row.split(",")}
    leaders = {row.split(",")[0] for row in cycles["members"] if row}
    assert leaders and not leaders & humans  # every platoon has a CAV leader
    assert int(summary["self_driving_members"]) >= len(members & humans) > 0
    collisions = pd.read_csv(tmp_path / "collisions.csv")
    controlled = (members - humans) | set(cycles["facilitator"])
    both = collisions[collisions["collider"].isin(controlled) & collisions["victim"].isin(controlled)]
    assert len(both) == 0
    assert summary["teleports"] == 0


@pytest.mark.integration
@pytest.mark.parametrize(
    ("scenario", "share", "seed", "duration_s"),
    [
        # a human-driven jam wave in the merge area: members changed into the braking through lane
        # and were rear-ended by the members behind them (4 collisions at t = 381-390 s before the fix)
        ("2B", 0.8, 1, 420.0),
        # a platoon's CAV head steered into the slower self-driving tail of the platoon before, on
        # the ramp (t = 849.6 s before the fix)
        ("2B", 0.2, 1, 900.0),
    ],
)
def test_the_sweeps_collisions_among_cavs_are_gone(
    tmp_path: Path, scenario: str, share: float, seed: int, duration_s: float
) -> None:
    """The failing runs of the penetration sweep, up to just past their first collision: none now.

    Uncontrolled merging while CoMC is off: the per-vehicle strategies need a corridor of CAVs.
    """
    uncontrolled = [("adaptive.off_mode", "base"), *ANY_SHARE]
    sc = load_scenario(scenario, overrides=uncontrolled).with_duration(duration_s).with_cav_share(share)
    summary = simulate(sc, CONTROLLERS["comc"](sc, seed), seed, tmp_path)
    humans = {a.veh_id for a in arrivals(sc, seed) if not a.cav}
    collisions = pd.read_csv(tmp_path / "collisions.csv")
    cavs = collisions[~collisions["collider"].isin(humans) & ~collisions["victim"].isin(humans)]
    assert len(cavs) == 0, cavs
    assert summary["collisions"] == 0 and summary["teleports"] == 0


def test_below_its_least_cav_share_comc_runs_as_the_base_case_and_says_why(tmp_path: Path) -> None:
    sc = load_scenario("2C", overrides=[("adaptive.off_mode", "base")]).with_cav_share(0.95)
    for name in ("comc-oracle", "comc"):
        ctl: Any = CONTROLLERS[name](sc, 1)
        assert not ctl.active and "min_cav_share = 1: with human drivers" in ctl.inactive_reason
        assert not ctl.needs.acts  # the base case: SUMO runs alone
    anyway = load_scenario("2C", overrides=ANY_SHARE).with_cav_share(0.95)
    oracles: list[Any] = [CONTROLLERS["comc-oracle"](s, 1) for s in (anyway, load_scenario("2C"))]
    assert all(ctl.active for ctl in oracles)
    short = sc.with_duration(60.0)
    for name in ("comc-oracle", "comc"):
        summary = simulate(short, CONTROLLERS[name](short, 1), 1, tmp_path / name)
        assert summary["comc_active"] is False and "min_cav_share" in str(summary["comc_inactive_reason"])
        assert summary["controller"] == name
