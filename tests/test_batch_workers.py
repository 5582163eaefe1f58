"""Long-lived batch workers: runs in one worker equal fresh-process runs; a dead worker fails one run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.experiments.batch import run_batch, run_on_processes
from comc_sim.experiments.spec import BatchSpec, RunTask
from comc_sim.experiments.worker_pool import WorkerDied, imap_unordered
from comc_sim.sim.metrics import simulated

COMC = str(Path(sys.executable).parent / "comc")

TABLES = ("vehicles.parquet", "trajectories.parquet", "cross_sections.parquet")
"""Derived tables every run writes (CoMC's ``cycles`` besides)."""


def _summary(run: Path) -> dict[str, object]:
    return simulated(json.loads((run / "summary.json").read_text()))


@pytest.mark.integration
def test_consecutive_runs_in_one_worker_equal_the_same_runs_in_fresh_processes(tmp_path: Path) -> None:
    # CoMC's fixed plan first (it holds, releases and re-modes vehicles), then base and CoMC again:
    # any SUMO or controller state left in the worker would show in the later runs
    order = (("comc-oracle", 1), ("base", 2), ("comc-oracle", 2))
    tasks = [RunTask("2C", controller, seed, 240.0) for controller, seed in order]
    batch = tmp_path / "batch"
    (batch / "runs").mkdir(parents=True)
    outcomes = list(run_on_processes(tasks, batch, jobs=1))
    assert [o["status"] for o in outcomes] == ["done"] * 3
    assert len({o["worker_pid"] for o in outcomes}) == 1, "the runs did not share one worker"
    for task in tasks:
        fresh = tmp_path / "fresh" / task.key
        options = ["--controller", task.controller, "--seed", str(task.seed), "--out", str(fresh)]
        subprocess.run(
            [COMC, "run", task.scenario, *options, "--duration", str(task.duration_s), "--no-progress"],
            check=True,
            capture_output=True,
        )
        pooled = batch / "runs" / task.key
        assert _summary(pooled) == _summary(fresh), task.key
        names = TABLES + (("cycles.parquet",) if task.controller == "comc-oracle" else ())
        for name in names:
            pd.testing.assert_frame_equal(pd.read_parquet(pooled / name), pd.read_parquet(fresh / name))
    first = _summary(batch / "runs" / "2C-comc-oracle-s1")
    assert first["cycles"], "CoMC ran no cycle: the test shows nothing"


def _exit_with(code: int) -> int:
    if code:
        os._exit(code)  # a worker dying without a word, as in a crash inside SUMO
    return os.getpid()


def test_the_pool_replaces_a_dead_worker_and_fails_only_its_call() -> None:
    results = dict(imap_unordered(_exit_with, [(0,), (3,), (0,), (0,)], jobs=1))
    assert isinstance(results[1], WorkerDied) and results[1].exitcode == 3
    assert "exited with status 3" in str(results[1])
    assert results[0] != results[2] == results[3]  # a fresh worker after the death, then reused


@pytest.mark.integration
def test_a_run_whose_worker_is_killed_is_recorded_and_the_batch_goes_on(tmp_path: Path) -> None:
    spec = BatchSpec(scenarios=("1A",), controllers=("base",), seeds=(1, 2, 3), duration_s=600.0)
    out = tmp_path / "batch"
    killed: list[int] = []

    def kill_the_first_run() -> None:  # kill -9 the worker of 1A-base-s1 mid-run (the OOM killer)
        deadline = time.monotonic() + 120
        while not killed and time.monotonic() < deadline:
            for partial in (out / "runs").glob(".1A-base-s1.partial-*"):
                pid = int(partial.name.rsplit("-", 1)[1])
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            time.sleep(0.02)

    killer = threading.Thread(target=kill_the_first_run)
    killer.start()
    result = run_batch(spec, out, jobs=1, progress=False)
    killer.join()
    assert killed, "the run was never seen running"
    assert list(result.failed) == ["1A-base-s1"]
    assert f"worker {killed[0]} killed by signal {int(signal.SIGKILL)}" in result.failed["1A-base-s1"]
    assert sorted(result.done) == ["1A-base-s2", "1A-base-s3"]
    record = json.loads((out / "failed" / "1A-base-s1.json").read_text())
    assert record["task"]["seed"] == 1 and "worker died" in record["error"]
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["1A-base-s2", "1A-base-s3"]
    again = run_batch(spec, out, jobs=1, progress=False)  # and the failed run is redone on resume
    assert again.ok and again.done == ["1A-base-s1"]
    assert not (out / "failed" / "1A-base-s1.json").exists()
