"""SUMO's warnings: counted by kind from the run's log, kept off the console unless --verbose."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from comc_sim.sim.sumo_log import count_warnings, warning_kind

COMC = str(Path(sys.executable).parent / "comc")


@pytest.mark.parametrize(
    ("line", "kind"),
    [
        ("Column based formats are still experimental. Autodetection only works for ...", "column_format"),
        ("Vehicle 'main.17' performs emergency braking on lane 'acc_1' with decel=9.00", "emergency_braking"),
        ("Vehicle 'ramp.3' performs emergency stop at the end of lane 'acc_0'", "emergency_stop"),
        ("Vehicle 'main.4'; collision with vehicle 'main.3', lane='acc_1', gap=-0.20", "collision"),
        ("Teleporting vehicle 'ramp.9'; waited too long (jam), lane='ramp_0', time=400.00.", "teleport"),
        ("Something else entirely.", "other"),
    ],
)  # fmt: skip
def test_each_kind_of_warning_is_told_apart(line: str, kind: str) -> None:
    assert warning_kind(line) == kind


def test_count_reads_only_warning_lines(tmp_path: Path) -> None:
    log = tmp_path / "sumo.log"
    log.write_text(
        "Loading done.\n"
        "Warning: Column based formats are still experimental.\n"
        "Warning: Column based formats are still experimental.\n"
        "Warning: Vehicle 'a' performs emergency braking on lane 'acc_1'\n"
        "Warning: Something new.\n"
        "Simulation ended at time: 10.00.\n"
    )
    assert count_warnings(log) == {"column_format": 2, "emergency_braking": 1, "other": 1}
    assert count_warnings(tmp_path / "none.log") == {}


@pytest.mark.integration
def test_sumo_warnings_go_to_the_log_and_summary_not_the_console(tmp_path: Path) -> None:
    quiet = subprocess.run(
        [COMC, "run", "1A", "--duration", "60", "--out", str(tmp_path / "q")], capture_output=True, text=True
    )
    assert quiet.returncode == 0, quiet.stderr
    assert "Warning" not in quiet.stderr and "Warning" not in quiet.stdout
    assert "1A seed 1" in quiet.stderr  # the progress bar is still shown
    log_warnings = (tmp_path / "q" / "sumo.log").read_text().count("Warning: ")
    summary = json.loads((tmp_path / "q" / "summary.json").read_text())
    assert log_warnings >= 1 and sum(summary["sumo_warnings"].values()) == log_warnings
    assert summary["sumo_warnings"]["column_format"] >= 1
    loud = subprocess.run(
        [COMC, "run", "1A", "--duration", "60", "--out", str(tmp_path / "v"), "--verbose", "--no-progress"],
        capture_output=True,
        text=True,
    )
    assert loud.returncode == 0
    assert loud.stderr.count("Warning: ") == log_warnings
