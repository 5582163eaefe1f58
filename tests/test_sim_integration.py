"""The runner on the real SUMO and the real network (short horizons)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from comc_sim.cli import app
from comc_sim.controllers import BaseController
from comc_sim.controllers.base import NO_NEEDS, Facade, LaneChanges
from comc_sim.corridor.demand import Arrival
from comc_sim.corridor.scenario import load_scenario
from comc_sim.planner.inputs import builtin_scenario_dir
from comc_sim.sim.metrics import simulated
from comc_sim.sim.runner import Backend, simulate, sumo_binary

pytestmark = pytest.mark.integration


def _summary_without_wall(run_dir: Path) -> dict[str, object]:
    return simulated(json.loads((run_dir / "summary.json").read_text()))


def test_lone_vehicles_have_no_delay(tmp_path: Path) -> None:
    sc = load_scenario("1A").with_duration(200.0)
    lone = [Arrival("main.0", "main", 0.0), Arrival("ramp.0", "ramp", 100.0)]
    result = simulate(sc, BaseController(), 1, tmp_path, arrivals=lone)
    assert result["vehicles_completed"] == 2
    assert abs(float(result["mainline_delay_s"])) < 1.0
    # a lone ramp vehicle must still accelerate from 60 to 120 km/h on the acceleration lane
    v_r, v_o, a = 60 / 3.6, 120 / 3.6, sc.w99.cc8_mps2
    kinematic_s = (v_o - v_r) ** 2 / (2 * a * v_o)
    assert abs(float(result["ramp_delay_s"]) - kinematic_s) < 1.0
    assert result["collisions"] == result["teleports"] == result["emergency_brakes"] == 0


def test_counts_match_demand_and_conservation(tmp_path: Path) -> None:
    sc = load_scenario("1A").with_duration(900.0)
    result = simulate(sc, BaseController(), 11, tmp_path)
    lam_main, lam_ramp = 1600 * 0.25, 300 * 0.25
    assert abs(int(result["vehicles_demanded_main"]) - lam_main) < 4 * lam_main**0.5
    assert abs(int(result["vehicles_demanded_ramp"]) - lam_ramp) < 4 * lam_ramp**0.5
    vehicles = pd.read_parquet(tmp_path / "vehicles.parquet")
    inserted = int(vehicles["inserted"].sum())
    assert inserted + int(result["insertion_backlog"]) == len(vehicles)
    main_waiting = int((~vehicles.loc[vehicles["stream"] == "main", "inserted"].astype(bool)).sum())
    assert main_waiting + int(result["insertion_backlog_ramp"]) == int(result["insertion_backlog"])
    arrived = int(vehicles["arrival_s"].notna().sum())
    assert inserted == arrived + int(result["running_at_end"])
    done = vehicles[vehicles["completed"]]
    assert (done["travel_time_s"] >= done["ideal_time_s"] - 0.5).all()
    for name in ("trajectories.parquet", "cross_sections.parquet", "sumo.sumocfg", "config.json"):
        assert (tmp_path / name).exists()
    traj = pd.read_parquet(tmp_path / "trajectories.parquet")
    assert traj["x_m"].between(-1500, 500).all()
    cs = pd.read_parquet(tmp_path / "cross_sections.parquet")
    assert sorted(cs["dist_m"].unique()) == [500.0 + 100 * i for i in range(21)]


def test_same_seed_same_outputs_other_seed_differs(tmp_path: Path) -> None:
    sc = load_scenario("2C").with_duration(300.0)
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        simulate(sc, BaseController(), seed, tmp_path / name)
    assert _summary_without_wall(tmp_path / "a") == _summary_without_wall(tmp_path / "b")
    assert _summary_without_wall(tmp_path / "a") != _summary_without_wall(tmp_path / "c")
    for table in ("vehicles", "trajectories", "cross_sections"):
        pd.testing.assert_frame_equal(
            pd.read_parquet(tmp_path / "a" / f"{table}.parquet"),
            pd.read_parquet(tmp_path / "b" / f"{table}.parquet"),
        )
    assert not pd.read_parquet(tmp_path / "a" / "vehicles.parquet").equals(
        pd.read_parquet(tmp_path / "c" / "vehicles.parquet")
    )


def test_sumocfg_replays_the_run_with_plain_sumo(tmp_path: Path) -> None:
    sc = load_scenario("2B").with_duration(300.0)
    simulate(sc, BaseController(), 3, tmp_path / "lib", backend=Backend.LIBSUMO)
    shutil.copytree(tmp_path / "lib", tmp_path / "cli")
    subprocess.run(
        [sumo_binary(), "-c", "sumo.sumocfg"], cwd=tmp_path / "cli", check=True, capture_output=True
    )
    for name in ("sumo_tripinfo.parquet", "sumo_passages.parquet", "sumo_cross_sections.parquet"):
        pd.testing.assert_frame_equal(
            pd.read_parquet(tmp_path / "lib" / name), pd.read_parquet(tmp_path / "cli" / name)
        )


class HoldProbe:
    """Holds the first ramp vehicle at 100 m before MP for 20 s, then releases it."""

    decision_period_s = 0.1
    needs = NO_NEEDS

    def __init__(self) -> None:
        self.held: str | None = None
        self.stopped_x_m: float | None = None
        self.released_at_s: float | None = None
        self.order_ok = True
        self.gap_errors_m: list[float] = []

    def start(self, sim: Facade) -> None:
        assert sim.step_length_s() == pytest.approx(0.1)

    def step(self, sim: Facade) -> None:
        for stream in ("main", "ramp"):
            xs = [sim.x_m(v) for v in sim.vehicles(stream)]
            self.order_ok &= xs == sorted(xs, reverse=True)
            # approaching: the vehicles before MP, upstream-first (the tail of vehicles(), reversed)
            before = sim.approaching(stream)
            upstream_first = sim.vehicles(stream)[::-1]
            self.order_ok &= before == upstream_first[: len(before)]
            self.order_ok &= all(sim.x_m(v) <= 0 for v in before)
            self.order_ok &= all(sim.x_m(v) >= 0 for v in upstream_first[len(before) :])
        main = sim.vehicles("main")
        if len(main) == 2:
            found = sim.leader(main[1])
            assert found is not None and found[0] == main[0]
            gap_m = sim.x_m(main[0]) - sim.x_m(main[1]) - 4.37
            self.gap_errors_m.append(abs(found[1] - gap_m))
        ramp = sim.vehicles("ramp")
        if self.held is None and ramp:
            self.held = ramp[-1]
            assert sim.stream(self.held) == "ramp"
            sim.hold(self.held, -100.0)
        if self.held and self.stopped_x_m is None and sim.is_stopped(self.held):
            self.stopped_x_m = sim.x_m(self.held)
            self.stopped_at_s = sim.time_s()
        if (
            self.stopped_x_m is not None
            and self.released_at_s is None
            and sim.time_s() >= self.stopped_at_s + 20
        ):
            sim.release(self.held)  # type: ignore[arg-type]
            self.released_at_s = sim.time_s()

    def summary(self) -> dict[str, object]:
        return {"controller": "hold-probe"}

    def tables(self) -> dict[str, pd.DataFrame]:
        return {"probe": pd.DataFrame({"held": [self.held], "stopped_x_m": [self.stopped_x_m]})}


def test_facade_hold_and_release(tmp_path: Path) -> None:
    sc = load_scenario("1A").with_duration(200.0)
    probe = HoldProbe()
    lone = [Arrival("main.0", "main", 0.0), Arrival("ramp.0", "ramp", 5.0), Arrival("main.1", "main", 10.0)]
    result = simulate(sc, probe, 1, tmp_path, arrivals=lone)
    assert probe.order_ok
    assert probe.gap_errors_m and max(probe.gap_errors_m) < 1e-3
    assert probe.stopped_x_m == pytest.approx(-100.0, abs=0.1)
    assert probe.released_at_s is not None
    assert result["vehicles_completed"] == 3
    assert float(result["ramp_delay_s"]) > 20.0
    assert (tmp_path / "probe.parquet").exists()


def test_cli_bad_scenario_is_one_line_exit_2(tmp_path: Path) -> None:
    shutil.copy(builtin_scenario_dir() / "defaults.toml", tmp_path / "defaults.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('extends = "defaults.toml"\n[demand]\nmain_vph = 1600.0\nramp_vph = -1.0\n')
    result = CliRunner().invoke(app, ["run", str(bad), "--duration", "10", "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "bad.toml [demand].ramp_vph: -1.0 is out of range" in result.output
    assert "Traceback" not in result.output


def test_cli_run_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = CliRunner().invoke(
        app, ["run", "1B", "--duration", "360", "--seed", "2", "--out", str(out), "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "mainline_travel_time_s",
        "ramp_travel_time_s",
        "overall_travel_time_s",
        "mainline_delay_s",
        "ramp_delay_s",
        "overall_delay_s",
        "throughput_vph",
        "vehicles_completed",
        "insertion_backlog",
        "collisions",
        "teleports",
        "emergency_brakes",
        "seed",
        "sumo_version",
        "wall_s",
        "control_cpu_s",
        "sumo_cpu_s",
        "libsumo_calls",
    ):
        assert key in summary
    for cmd in (
        ["plot", "trajectories", str(out), "--window", "0", "300", "-o", str(tmp_path / "t.png")],
        ["plot", "contour", str(out), "-o", str(tmp_path / "c.png")],
    ):
        plotted = CliRunner().invoke(app, cmd)
        assert plotted.exit_code == 0, plotted.output
    assert (tmp_path / "t.png").stat().st_size > 10_000
    assert (tmp_path / "c.png").stat().st_size > 10_000


def test_every_run_reports_what_its_control_and_sumo_cost(tmp_path: Path) -> None:
    from comc_sim.controllers import CONTROLLERS

    sc = load_scenario("2C").with_duration(300.0)
    comc = simulate(sc, CONTROLLERS["comc-oracle"](sc, 1), 1, tmp_path / "comc")
    steps = round(300.0 / sc.run.step_length_s)
    assert comc["libsumo_calls"] > steps  # a read of the time at least, every step
    assert comc["control_cpu_s"] > 0 and 0 < comc["sumo_cpu_s"] < comc["wall_s"]
    base = simulate(sc, BaseController(), 1, tmp_path / "base")  # the plain binary alone
    assert base["libsumo_calls"] == 0 and base["control_cpu_s"] == 0.0
    assert 0 < base["sumo_cpu_s"] < 2 * base["wall_s"]


class CommandProbe:
    """Commands every vehicle each step and checks the kept reads against SUMO's own after each command."""

    name = "command-probe"
    decision_period_s = 0.1
    needs = NO_NEEDS

    def __init__(self) -> None:
        self.checked = 0
        self.mismatches = 0

    def start(self, sim: Facade) -> None:
        pass

    def step(self, sim: Facade) -> None:
        raw = sim._sumo  # type: ignore[attr-defined]  # the run's libsumo, to check the facade
        if sim.time_s() != raw.simulation.getTime():
            self.mismatches += 1
        for veh in sim.vehicles("main") + sim.vehicles("ramp"):
            before = (sim.x_m(veh), sim.speed_mps(veh))
            sim.set_speed(veh, max(0.0, before[1] - 0.5))
            sim.cap_speed(veh)
            sim.set_lane_changes(veh, LaneChanges.COMMANDED)
            x = raw.vehicle.getLanePosition(veh) + sim.geometry().edge_start_x_m(raw.vehicle.getRoadID(veh))
            if (sim.x_m(veh), sim.speed_mps(veh)) != before or before != (x, raw.vehicle.getSpeed(veh)):
                self.mismatches += 1
            self.checked += 1

    def summary(self) -> dict[str, object]:
        return {}

    def tables(self) -> dict[str, pd.DataFrame]:
        return {}


def test_commands_change_no_read_before_sumo_steps(tmp_path: Path) -> None:
    """The facade keeps a step's reads through speed, mode and lane-change commands: SUMO agrees."""
    probe = CommandProbe()
    simulate(load_scenario("2C").with_duration(120.0), probe, 1, tmp_path)
    assert probe.checked > 1000 and probe.mismatches == 0
