"""Batches: resume after kill -9, failures recorded, aggregation by hand, the Dask path."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.config import ConfigError
from comc_sim.experiments.batch import check_made_alike, run_batch, run_folder
from comc_sim.experiments.report import write_report
from comc_sim.experiments.spec import BatchSpec, RunTask, load_spec
from comc_sim.planner.inputs import builtin_scenario_dir

COMC = str(Path(sys.executable).parent / "comc")


def write_spec(path: Path, body: str) -> Path:
    path.write_text(body)
    return path


def test_spec_errors_name_file_and_key(tmp_path: Path) -> None:
    bad = write_spec(tmp_path / "b.toml", 'scenarios = ["1A"]\ncontrollers = ["bse"]\n')
    with pytest.raises(ConfigError, match=r"b\.toml: controllers: 'bse' unknown"):
        load_spec(bad)
    with pytest.raises(ConfigError, match="seeds must be"):
        load_spec(write_spec(tmp_path / "c.toml", 'scenarios = ["1A"]\nseeds = [1, -2]\n'))
    with pytest.raises(ConfigError, match=r"unknown key 'seed'"):
        load_spec(write_spec(tmp_path / "d.toml", 'scenarios = ["1A"]\nseed = 3\n'))
    spec = load_spec(write_spec(tmp_path / "e.toml", 'scenarios = ["1A", "2C"]\nseeds = 3\n'))
    assert spec.seeds == (1, 2, 3) and len(spec.tasks()) == 12


def test_paper_batch_is_the_paper_experiment() -> None:
    spec = load_spec("paper")
    assert spec.scenarios == ("1A", "1B", "1C", "2A", "2B", "2C")
    assert spec.controllers == ("base", "comc-oracle", "alinea") and len(spec.seeds) == 10
    assert spec.duration_s == 7200.0 and len(spec.tasks()) == 180


def test_the_ramp_delay_split_is_tabulated_beside_the_models(tmp_path: Path) -> None:
    batch = tmp_path / "batch"
    names = ("approach", "formation", "wait_f", "release", "merge", "downstream")
    parts = dict(zip(names, (4.0, 20.0, 10.0, 3.0, 0.0, 3.0), strict=True))
    model = dict(zip(names, (3.0, 18.0, 0.0, 3.6, 0.0, 3.3), strict=True))
    for seed, extra in ((1, 0.0), (2, 2.0)):
        fake_run(batch, "1A", "comc-oracle", seed, 2.0, 40.0 + extra)
        path = batch / "runs" / f"1A-comc-oracle-s{seed}" / "summary.json"
        summary = json.loads(path.read_text())
        summary.update({f"ramp_delay_{p}_s": v + (extra if p == "wait_f" else 0.0) for p, v in parts.items()})
        summary.update({f"model_ramp_delay_{p}_s": v for p, v in model.items()})
        summary["model_ramp_delay_s"] = sum(model.values())
        path.write_text(json.dumps(summary))
    fake_run(batch, "1A", "base", 1, 9.0, 12.0)  # base runs have no split
    write_report(batch, figures=False)
    split = pd.read_csv(batch / "ramp_delay_split.csv").set_index("scenario")
    assert split.loc["1A", "ramp_delay_s"] == pytest.approx(41.0)
    assert split.loc["1A", "wait_f"] == pytest.approx(11.0)
    assert split.loc["1A", "model_formation"] == pytest.approx(18.0)
    assert split.loc["1A", "ratio"] == pytest.approx(41.0 / 27.9)
    report = (batch / "report.md").read_text()
    assert "| 1A | 2 | 41.0 [27.9] | 1.47 | 4.0 [3.0] | 20.0 [18.0] | 11.0 [0.0]" in report


@pytest.mark.integration
def test_killed_batch_resumes_without_losing_or_repeating_runs(tmp_path: Path) -> None:
    spec = write_spec(
        tmp_path / "s.toml", 'scenarios = ["1A"]\ncontrollers = ["base"]\nseeds = 4\nduration_s = 60.0\n'
    )
    out = tmp_path / "batch"
    proc = subprocess.Popen(
        [COMC, "batch", str(spec), "--out", str(out), "--jobs", "1", "--no-progress"],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    first = out / "runs" / "1A-base-s1" / "summary.json"
    deadline = time.monotonic() + 120
    while not first.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert first.exists(), "the first run did not finish in time"
    os.killpg(proc.pid, signal.SIGKILL)  # kill -9 the batch and its worker, mid-way
    proc.wait()
    completed_before = sorted(p.parent.name for p in (out / "runs").glob("*/summary.json"))
    assert len(completed_before) < 4, "the batch finished before it could be killed"
    stamp = first.stat().st_mtime_ns
    result = run_batch(load_spec(spec), out, jobs=1, progress=False)
    assert result.ok
    assert sorted(result.skipped) == completed_before  # nothing redone
    assert sorted(result.done + result.skipped) == [f"1A-base-s{i}" for i in range(1, 5)]
    assert first.stat().st_mtime_ns == stamp
    folders = sorted(p.name for p in (out / "runs").iterdir())
    assert folders == [f"1A-base-s{i}" for i in range(1, 5)]  # no partial folders, no duplicates
    for i in range(1, 5):
        summary = json.loads((out / "runs" / f"1A-base-s{i}" / "summary.json").read_text())
        assert summary["seed"] == i and summary["duration_s"] == 60.0


@pytest.mark.integration
def test_a_failing_run_is_recorded_and_the_batch_goes_on(tmp_path: Path) -> None:
    defaults = builtin_scenario_dir() / "defaults.toml"
    scenario = tmp_path / "short-ramp.toml"
    scenario.write_text(
        f'extends = "{defaults}"\n[network]\nramp_m = 300.0\n[control]\nmax_hold_distance_m = 100.0\n'
        "[demand]\nmain_vph = 1800.0\nramp_vph = 500.0\n"
        "[planner]\nramp_storage = false\n"  # the paper's model plans a WP the 300 m ramp cannot hold
    )
    spec = write_spec(
        tmp_path / "s.toml",
        'scenarios = ["short-ramp.toml"]\ncontrollers = ["comc-oracle", "base"]\n'
        "seeds = [1]\nduration_s = 30.0\n",
    )
    out = tmp_path / "batch"
    result = run_batch(load_spec(spec), out, jobs=2, progress=False)
    assert list(result.failed) == ["short-ramp-comc-oracle-s1"]
    assert "does not fit on the 300 m ramp" in result.failed["short-ramp-comc-oracle-s1"]
    assert result.done == ["short-ramp-base-s1"]
    record = json.loads((out / "failed" / "short-ramp-comc-oracle-s1.json").read_text())
    assert record["task"]["controller"] == "comc-oracle" and "Traceback" in record["traceback"]
    status = json.loads((out / "batch-status.json").read_text())
    assert list(status["failed"]) == ["short-ramp-comc-oracle-s1"]
    cli = subprocess.run(
        [COMC, "batch", str(spec), "--out", str(out), "--no-progress"], capture_output=True, text=True
    )
    assert cli.returncode == 1 and "failed short-ramp-comc-oracle-s1" in cli.stderr


def fake_run(batch: Path, scenario: str, controller: str, seed: int, main: float, ramp: float) -> None:
    """A run folder with a hand-made summary (overall = the vehicle-weighted mix is not needed here)."""
    folder = batch / "runs" / f"{scenario}-{controller}-s{seed}"
    folder.mkdir(parents=True)
    summary = {
        "scenario": scenario,
        "seed": seed,
        "duration_s": 7200.0,
        "sumo_version": "test",
        "controller": controller,
        "mainline_delay_s": main,
        "ramp_delay_s": ramp,
        "overall_delay_s": (main + ramp) / 2,
        "mainline_travel_time_s": 76.2 + main,
        "ramp_travel_time_s": 55.2 + ramp,
        "overall_travel_time_s": 70.0 + (main + ramp) / 2,
        "throughput_vph": 2000.0 + seed,
        "vehicles_completed": 100,
        "insertion_backlog": 0,
        "mean_insertion_delay_s": 0.5,
        "collisions": 0,
        "teleports": 0,
        "emergency_brakes": seed % 2,
    }
    (folder / "summary.json").write_text(json.dumps(summary))
    (folder / "task.json").write_text(
        json.dumps({"scenario": scenario, "controller": controller, "seed": seed})
    )


def test_aggregation_against_hand_computed_numbers(tmp_path: Path) -> None:
    batch = tmp_path / "batch"
    for seed, main in zip((1, 2, 3), (10.0, 12.0, 14.0), strict=True):
        fake_run(batch, "2C", "base", seed, main, 20.0)
        fake_run(batch, "2C", "comc-oracle", seed, main / 2, 30.0)
    write_report(batch, figures=False)
    table6 = pd.read_csv(batch / "table6_delay.csv").set_index("controller")
    # mean 12, sample std 2, t(0.975, 2) = 4.302653 -> CI half-width 4.302653 * 2 / sqrt(3) = 4.968275
    assert table6.loc["base", "mainline_delay_s"] == pytest.approx(12.0)
    assert table6.loc["base", "mainline_delay_s_ci95"] == pytest.approx(4.968275, rel=1e-6)
    assert table6.loc["base", "ramp_delay_s_ci95"] == pytest.approx(0.0)
    assert table6.loc["comc-oracle", "mainline_delay_s"] == pytest.approx(6.0)
    assert table6.loc["base", "paper_mainline_delay_s"] == pytest.approx(235.72)  # the paper's 2C base
    changes = pd.read_csv(batch / "changes.csv")
    row = changes[(changes["measure"] == "delay") & (changes["stream"] == "ramp")].iloc[0]
    assert row["change_pct"] == pytest.approx(50.0)  # 20 -> 30 s
    assert row["paper_change_pct"] == pytest.approx(100 * (57.57 - 72.81) / 72.81)
    safety = pd.read_csv(batch / "safety.csv")
    assert safety["emergency_brakes"].tolist() == [2, 2]  # seeds 1 and 3 had one each
    report = (batch / "report.md").read_text()
    assert "| 2C | base | 3 | 12.00 ± 4.97 [235.72]" in report
    # ramp +50 % against the paper's -20.9 %, overall 16 -> 18 s (+12.5 %) against -91.6 %
    assert "delay changes that agree with the paper's: 0 of 2." in report
    assert not math.isnan(table6.loc["comc-oracle", "overall_delay_s"])


def test_a_comc_only_batch_reports_without_the_comparison(tmp_path: Path) -> None:
    """A sensitivity batch (experiments/no-tsw.toml) has no base runs to compare with."""
    batch = tmp_path / "batch"
    for seed in (1, 2):
        fake_run(batch, "2C", "comc-oracle", seed, 5.0, 30.0)
    write_report(batch, figures=False)
    report = (batch / "report.md").read_text()
    assert "| 2C | CoMC | 2 | 5.00" in report
    assert "nothing to compare" in report


@pytest.mark.integration
def test_dask_cluster_runs_the_same_grid(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    spec = BatchSpec(scenarios=("1A",), controllers=("base",), seeds=(1, 2), duration_s=30.0)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        result = run_batch(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert result.ok and sorted(result.done) == ["1A-base-s1", "1A-base-s2"]
    local = run_batch(spec, tmp_path / "local", jobs=2, progress=False)
    assert local.ok
    for key in result.done:  # the same seed gives the same numbers wherever it runs
        a = json.loads((tmp_path / "dask" / "runs" / key / "summary.json").read_text())
        b = json.loads((tmp_path / "local" / "runs" / key / "summary.json").read_text())
        assert (
            a["overall_delay_s"] == b["overall_delay_s"]
            and a["vehicles_completed"] == b["vehicles_completed"]
        )


def test_a_meter_without_storage_is_refused_when_the_batch_is_loaded(tmp_path: Path) -> None:
    """ALINEA's storage is checked with the spec, not in each worker after the batch has begun."""
    defaults = builtin_scenario_dir() / "defaults.toml"
    meter = "[demand]\nmain_vph = 1800.0\nramp_vph = 500.0\n[alinea]\nqueue_reserve_m = 600.0\n"
    (tmp_path / "no-storage.toml").write_text(f'extends = "{defaults}"\n{meter}')
    body = 'scenarios = ["no-storage.toml"]\ncontrollers = ["base", "{}"]\n'
    load_spec(write_spec(tmp_path / "base.toml", body.format("comc-oracle")))  # no meter: nothing to check
    with pytest.raises(ConfigError, match=r"no-storage\.toml \[alinea\] .*queue_reserve_m = 600"):
        load_spec(write_spec(tmp_path / "meter.toml", body.format("alinea")))


def test_a_horizon_of_zero_is_the_scenarios_own(tmp_path: Path) -> None:
    """A spec without duration_s may reuse runs made for the scenario's horizon, not others."""
    made = RunTask("2C", "base", 1, duration_s=7200.0)
    folder = run_folder(tmp_path, made)
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text("{}")
    (folder / "task.json").write_text(json.dumps(dataclasses.asdict(made)))
    check_made_alike(tmp_path, dataclasses.replace(made, duration_s=0.0))  # 2C runs 7200 s: alike
    with pytest.raises(ConfigError, match=r"made with duration_s = 7200\.0, this batch asks for 3600\.0"):
        check_made_alike(tmp_path, dataclasses.replace(made, duration_s=3600.0))
