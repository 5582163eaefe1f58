"""A run of a few seconds works: SUMO's outputs without rows read as empty tables."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from comc_sim.cli import app

pytestmark = pytest.mark.integration


@pytest.mark.parametrize("controller", ["base", "comc-oracle", "comc"])
def test_a_run_shorter_than_the_first_insertion_writes_its_tables(controller: str, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = CliRunner().invoke(
        app, ["run", "2C", "--controller", controller, "--duration", "1", "--out", str(out), "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["duration_s"] == 1.0 and summary["vehicles_completed"] == 0
    assert summary["mainline_delay_s"] is None  # no vehicle completed: no mean
    assert pd.read_parquet(out / "vehicles.parquet").shape[0] == summary["vehicles_demanded"]
    assert pd.read_parquet(out / "trajectories.parquet").empty
    plot = CliRunner().invoke(app, ["plot", "trajectories", str(out), "-o", str(tmp_path / "t.png")])
    assert plot.exit_code == 2 and "no trajectory samples" in plot.stderr
    assert not (tmp_path / "t.png").exists()
