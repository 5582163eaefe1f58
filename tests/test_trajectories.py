"""The trajectories table streamed from SUMO's FCD, against the same table computed whole in pandas."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.controllers import BaseController
from comc_sim.corridor.scenario import load_scenario
from comc_sim.sim import records, sumo_files
from comc_sim.sim.arrow import ARROW_MEMORY_POOL
from comc_sim.sim.runner import simulate

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 600 s run of 2C (both streams, the merge loaded) whose raw FCD stays in the folder."""
    out = tmp_path_factory.mktemp("run")
    simulate(load_scenario("2C").with_duration(600.0), BaseController(), 5, out)
    return out


def whole_in_pandas(run_dir: Path, window_m: tuple[float, float]) -> pd.DataFrame:
    """The trajectories the slow obvious way: every FCD row in memory, x from the lane's edge start."""
    geometry = load_scenario("2C").network
    fcd = pd.read_parquet(run_dir / sumo_files.FCD).dropna(subset=["vehicle_id"])
    edge = fcd["vehicle_lane"].str.rsplit("_", n=1).str[0]
    start = edge.map({e: geometry.edge_start_x_m(e) for e in geometry.edge_lengths_m()})
    x_m = start.astype(float) + fcd["vehicle_pos"].astype(float)
    kept = fcd[(x_m >= window_m[0]) & (x_m <= window_m[1])]
    return pd.DataFrame(
        {
            "time_s": kept["timestep_time"].astype(float),
            "veh": kept["vehicle_id"],
            "stream": kept["vehicle_id"].str.split(".", n=1).str[0],
            "x_m": x_m[kept.index],
            "speed_mps": kept["vehicle_speed"].astype(float),
            "edge": edge[kept.index],
            "lane_index": kept["vehicle_lane"].str.rsplit("_", n=1).str[1].astype("int64"),
        }
    ).reset_index(drop=True)


def test_run_table_equals_the_whole_computation(run_dir: Path) -> None:
    scenario = load_scenario("2C")
    window_m = (scenario.run.trajectory_from_m, scenario.run.trajectory_to_m)
    expected = whole_in_pandas(run_dir, window_m)
    table = pd.read_parquet(run_dir / "trajectories.parquet")
    assert len(table) > 10_000  # both streams, ten minutes
    assert set(table["stream"]) == {"main", "ramp"}
    pd.testing.assert_frame_equal(table, expected, check_dtype=False)
    assert table["lane_index"].dtype == "int64" and table["x_m"].dtype == "float64"


def test_batches_do_not_change_the_table(
    run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    geometry = load_scenario("2C").network
    window_m = (-300.0, 100.0)  # a narrow window: most batches keep few rows, some none
    monkeypatch.setattr(records, "FCD_BATCH_ROWS", 997)
    rows = records.write_trajectories(run_dir / sumo_files.FCD, tmp_path / "t.parquet", geometry, window_m)
    table = pd.read_parquet(tmp_path / "t.parquet")
    assert rows == len(table) > 0
    pd.testing.assert_frame_equal(table, whole_in_pandas(run_dir, window_m), check_dtype=False)


def test_an_fcd_without_vehicles_gives_an_empty_table(run_dir: Path, tmp_path: Path) -> None:
    empty = tmp_path / "empty_fcd.parquet"
    pd.DataFrame().to_parquet(empty)
    rows = records.write_trajectories(empty, tmp_path / "t.parquet", load_scenario("2C").network, (-1.0, 1.0))
    table = pd.read_parquet(tmp_path / "t.parquet")
    assert rows == 0 and list(table.columns) == records.TRAJECTORY_SCHEMA.names


def pool_in_fresh_interpreter(code: str, env: dict[str, str]) -> str:
    """Arrow's default allocator after ``code`` runs in a fresh interpreter, then pyarrow is imported."""
    script = f"{code}\nimport pyarrow\nprint(pyarrow.default_memory_pool().backend_name)"
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
    return done.stdout.strip().splitlines()[-1]


def test_the_comc_command_makes_arrow_use_the_system_allocator_unless_the_user_chose() -> None:
    env = {k: v for k, v in os.environ.items() if k != "ARROW_DEFAULT_MEMORY_POOL"}
    cli = "import sys; sys.argv = ['comc', '--help']; from comc_sim.cli import main\n"
    cli += "try: main()\nexcept SystemExit: pass"
    plain = pool_in_fresh_interpreter("import comc_sim", env)
    assert plain != ARROW_MEMORY_POOL  # importing the package has no side effect
    assert pool_in_fresh_interpreter(cli, env) == ARROW_MEMORY_POOL == "system"
    assert pool_in_fresh_interpreter(cli, {**env, "ARROW_DEFAULT_MEMORY_POOL": "mimalloc"}) == "mimalloc"


def test_a_comc_run_without_cycles_has_no_marks_of_them(tmp_path: Path) -> None:
    """Run as the base case (below its least CAV share, or without a plan), CoMC writes an empty table."""
    from comc_sim.plots.runs import run_marks

    (tmp_path / "summary.json").write_text('{"plan": {"feasible": false}, "controller": "comc-oracle"}')
    pd.DataFrame().to_parquet(tmp_path / "cycles.parquet")
    marks = run_marks(tmp_path)
    assert not marks.facilitators and not marks.platoons and marks.positions_m == {"MP": 0.0}
