"""A controller that never acts runs on the plain ``sumo`` binary alone: the same run as on libsumo."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.controllers import CONTROLLERS, BaseController
from comc_sim.corridor.network import sumo_tool
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim.metrics import simulated
from comc_sim.sim.runner import Backend, Simulation, simulate
from comc_sim.sim.sumo_process import SumoError, SumoProcess

pytestmark = pytest.mark.integration

TABLES = ("vehicles", "trajectories", "cross_sections")
"""The derived tables of every run."""


def _summary_without_wall(run_dir: Path) -> dict[str, object]:
    return simulated(json.loads((run_dir / "summary.json").read_text()))


def _started_via_libsumo(run_dir: Path) -> bool:
    return "started via libsumo" in (run_dir / "sumo.log").read_text()


def test_a_base_run_is_the_plain_binary_and_the_same_run_as_on_libsumo(tmp_path: Path) -> None:
    """2C saturates within 600 s (collisions and emergency brakes included): every output the same."""
    scenario = load_scenario("2C").with_duration(600.0)
    simulate(scenario, BaseController(), 3, tmp_path / "alone")
    simulate(scenario, BaseController(), 3, tmp_path / "lib", backend=Backend.LIBSUMO)
    assert not _started_via_libsumo(tmp_path / "alone")
    assert _started_via_libsumo(tmp_path / "lib")
    summary = _summary_without_wall(tmp_path / "alone")
    assert summary["emergency_brakes"] > 0  # a run with something in it
    assert summary == _summary_without_wall(tmp_path / "lib")
    for table in TABLES:
        pd.testing.assert_frame_equal(
            pd.read_parquet(tmp_path / "alone" / f"{table}.parquet"),
            pd.read_parquet(tmp_path / "lib" / f"{table}.parquet"),
        )
    assert (tmp_path / "alone" / "collisions.csv").read_text() == (
        tmp_path / "lib" / "collisions.csv"
    ).read_text()


def test_a_controller_that_acts_runs_on_libsumo_and_may_not_run_alone(tmp_path: Path) -> None:
    scenario = load_scenario("2C").with_duration(60.0)
    controller = CONTROLLERS["comc-oracle"](scenario, 1)
    simulate(scenario, controller, 1, tmp_path / "comc")
    assert _started_via_libsumo(tmp_path / "comc")
    with pytest.raises(ValueError, match="acts during the run"):
        Simulation(scenario, controller, 1, tmp_path / "alone", backend=Backend.SUMO)


def test_progress_follows_the_time_sumo_reached(tmp_path: Path) -> None:
    scenario = load_scenario("1A").with_duration(300.0)
    simulate(scenario, BaseController(), 1, tmp_path)
    reached: list[float] = []
    SumoProcess(sumo_tool("sumo"), tmp_path / "sumo.sumocfg", progress_steps=600).follow(reached.append)
    assert reached == [0.0, 60.0, 120.0, 180.0, 240.0, 300.0]


def test_a_failed_sumo_says_its_error(tmp_path: Path) -> None:
    scenario = load_scenario("1A").with_duration(60.0)
    simulate(scenario, BaseController(), 1, tmp_path)
    (tmp_path / "corridor.net.xml").unlink()
    with pytest.raises(SumoError, match=r"exited with status 1: Error: File .*corridor\.net\.xml"):
        SumoProcess(sumo_tool("sumo"), tmp_path / "sumo.sumocfg").follow(lambda time_s: None)


def test_closing_the_run_stops_sumo(tmp_path: Path) -> None:
    """Ctrl-C, or an error on the Python side, while the binary runs: SUMO does not go on alone."""
    scenario = load_scenario("2C")  # 7200 s: many seconds of SUMO
    with Simulation(scenario, BaseController(), 1, tmp_path) as sim:
        assert sim._alone is not None
        process = sim._alone._process
        assert process.poll() is None
    assert process.poll() is not None


CHILD = """
import sys, time
from pathlib import Path
from comc_sim.corridor.network import sumo_tool
from comc_sim.sim.sumo_process import SumoProcess
sumo = SumoProcess(sumo_tool("sumo"), Path(sys.argv[1]))  # no step log: no pipe SUMO could die on
print(sumo._process.pid, flush=True)
time.sleep(600)
"""


@pytest.mark.skipif(sys.platform != "linux", reason="the parent-death signal is Linux's")
def test_sumo_dies_with_a_killed_runner(tmp_path: Path) -> None:
    """A batch worker killed with -9: its SUMO is killed too, not left writing into an abandoned folder."""
    with Simulation(load_scenario("2C"), BaseController(), 1, tmp_path):
        pass  # the run folder of a 7200 s run
    runner = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(tmp_path / "sumo.sumocfg")], stdout=subprocess.PIPE, text=True
    )
    assert runner.stdout is not None
    sumo_pid = int(runner.stdout.readline())
    os.kill(runner.pid, signal.SIGKILL)
    runner.wait()
    deadline = time.monotonic() + 10.0
    while _running(sumo_pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _running(sumo_pid)


def _running(pid: int) -> bool:
    """Whether the process runs (not gone, and not a zombie waiting to be reaped by its new parent)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _pid_of(argument: str) -> int | None:
    """The process whose command line holds ``argument`` (from /proc), or None."""
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if argument in cmdline.read_bytes().decode(errors="replace").split("\0"):
                return int(cmdline.parent.name)
        except OSError:  # it ended meanwhile
            continue
    return None


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc")
def test_ctrl_c_on_a_base_run_stops_it_and_its_sumo(tmp_path: Path) -> None:
    """Ctrl-C in a terminal (SIGINT to the foreground process group): exit 130, no SUMO left running."""
    out = tmp_path / "run"
    command = [str(Path(sys.executable).parent / "comc"), "run", "2C", "--out", str(out), "--no-progress"]
    runner = subprocess.Popen(command, start_new_session=True, stderr=subprocess.PIPE, text=True)
    cfg = str(out / "sumo.sumocfg")
    deadline = time.monotonic() + 30.0
    sumo_pid = None
    while sumo_pid is None and time.monotonic() < deadline:
        sumo_pid = _pid_of(cfg)
        time.sleep(0.05)
    assert sumo_pid is not None, "SUMO did not start"
    os.killpg(runner.pid, signal.SIGINT)
    _, stderr = runner.communicate(timeout=30)
    assert runner.returncode == 130
    assert "Traceback" not in stderr
    deadline = time.monotonic() + 5.0
    while _running(sumo_pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _running(sumo_pid)
