"""Ctrl-C on a real batch: a SIGINT to the batch's process group stops it within seconds, cleanly."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from comc_sim.sim.records import read_statistics

COMC = str(Path(sys.executable).parent / "comc")

STOP_WITHIN_S = 5.0
"""How long the batch may take to exit after SIGINT."""


def _complete(out: Path) -> list[str]:
    """Completed runs (a partial run's hidden folder may hold its summary before the rename)."""
    return sorted(
        p.parent.name for p in (out / "runs").glob("*/summary.json") if not p.parent.name.startswith(".")
    )


def _interruptible() -> None:
    """SIGINT as a terminal's Ctrl-C meets it: a shell's background job (nohup ... &) inherits it ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.integration
def test_sigint_stops_the_batch_and_its_workers_and_the_same_command_resumes(tmp_path: Path) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text('scenarios = ["1A"]\ncontrollers = ["base"]\nseeds = 4\nduration_s = 200.0\n')
    out = tmp_path / "batch"
    command = [COMC, "batch", str(spec), "--out", str(out), "--jobs", "2"]
    proc = subprocess.Popen(
        command, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=_interruptible,
    )
    deadline = time.monotonic() + 120
    while not _complete(out) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _complete(out), "no run completed in time"
    sent_s = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole process group
    _stdout, stderr = proc.communicate(timeout=60)
    stop_s = time.monotonic() - sent_s
    assert proc.returncode == 130
    assert stop_s < STOP_WITHIN_S
    assert "Traceback" not in stderr and "leaked" not in stderr
    last = stderr.strip().splitlines()[-1]
    found = re.fullmatch(
        rf"{re.escape(str(out))}: interrupted: (\d) of 4 runs complete; run the same command again to resume",
        last,
    )
    assert found, last
    complete = _complete(out)
    assert int(found.group(1)) == len(complete) < 4
    assert sorted(p.name for p in (out / "runs").iterdir()) == complete  # no partial run folders
    for name in complete:  # SUMO ends an interrupted run as if finished; such a run is not complete
        assert read_statistics(out / "runs" / name / "sumo_statistics.xml")["sumo_end_s"] == 200.0, name
    wait_until = time.monotonic() + 5.0
    while _group_alive(proc.pid) and time.monotonic() < wait_until:
        time.sleep(0.05)
    assert not _group_alive(proc.pid), "a worker outlived the batch"
    stamps = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    time.sleep(0.5)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == stamps  # nothing runs on after exit

    again = subprocess.run([*command, "--no-progress"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"{4 - len(complete)} runs done, {len(complete)} already complete, 0 failed" in again.stdout
    assert _complete(out) == [f"1A-base-s{i}" for i in range(1, 5)]
