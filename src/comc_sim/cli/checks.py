"""Checks of command-line options, made before a command writes anything.

Every check raises the one-line :func:`~comc_sim.cli.app.fail` exit naming the option and the value
that was given, and the allowed range or what is wrong, so a bad input never leaves a half-written
output behind.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from comc_sim.cli.app import fail
from comc_sim.config import SEED_MAX, ConfigError, check_range

if TYPE_CHECKING:
    from comc_sim.corridor.scenario import RunScenario

IMAGE_FORMATS = ("png", "pdf", "svg", "jpg", "jpeg", "tif", "tiff", "webp", "eps", "ps")
"""Image formats the plot commands write (matplotlib's Agg, PDF, SVG and PS backends)."""



def _duration_field() -> dataclasses.Field[float]:
    from comc_sim.corridor.run_spec import RunSpec

    return next(f for f in dataclasses.fields(RunSpec) if f.name == "duration_s")


def check_duration(duration_s: float, scenario: RunScenario) -> None:
    """``--duration`` within ``[run] duration_s``'s range and at least one simulation step long."""
    try:
        check_range(duration_s, _duration_field(), "--duration")
    except ConfigError as err:
        raise fail(str(err)) from None
    step_s = scenario.run.step_length_s
    longest_s = _duration_field().metadata["range"][1]
    if duration_s < step_s:
        raise fail(
            f"--duration {duration_s:g}: shorter than one simulation step ([run] step_length_s = "
            f"{step_s:g} s in {scenario.source}); allowed [{step_s:g}, {longest_s:g}] s"
        )


def check_seed(seed: int) -> None:
    """A seed SUMO accepts."""
    if not 0 <= seed <= SEED_MAX:
        raise fail(f"--seed {seed}: allowed whole numbers in [0, {SEED_MAX}]")


def check_jobs(jobs: int | None) -> None:
    """``--jobs``: at least one worker process."""
    if jobs is not None and jobs < 1:
        raise fail(f"--jobs {jobs}: must be at least 1")


def check_finite(option: str, value: float | None) -> None:
    """A number given on the command line is not NaN or infinite."""
    if value is not None and not math.isfinite(value):
        raise fail(f"{option} {value!r}: not a finite number")


def _writable_place(path: Path, option: str) -> None:
    """The nearest existing ancestor of ``path`` is a folder this process may write into."""
    ancestor = path.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise fail(f"{option} {path}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise fail(f"{option} {path}: cannot write into {ancestor} (permission denied)")


def check_out_dir(path: Path, option: str = "--out") -> None:
    """An output folder that exists as a folder or can be created."""
    if path.exists() and not path.is_dir():
        raise fail(f"{option} {path}: is an existing file, not a folder")
    if path.is_dir():
        if not os.access(path, os.W_OK | os.X_OK):
            raise fail(f"{option} {path}: cannot write into this folder (permission denied)")
        return
    _writable_place(path, option)


def check_image(path: Path, option: str = "-o") -> None:
    """An image file name with a supported extension, in a place that can be written."""
    suffix = path.suffix.lower().removeprefix(".")
    if suffix not in IMAGE_FORMATS:
        given = f"extension .{suffix}" if suffix else "no extension"
        raise fail(f"{option} {path}: {given}; allowed: {', '.join('.' + f for f in IMAGE_FORMATS)}")
    if path.is_dir():
        raise fail(f"{option} {path}: is an existing folder, not a file")
    folder = path.absolute().parent
    if not folder.is_dir():
        raise fail(f"{option} {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise fail(f"{option} {path}: cannot write into {folder} (permission denied)")


def check_window(window: tuple[float, float], first_s: float, last_s: float) -> None:
    """``--window START END``: finite, ordered and overlapping the run's recorded time."""
    start_s, end_s = window
    for value in window:
        check_finite("--window", value)
    if end_s <= start_s:
        raise fail(f"--window {start_s:g} {end_s:g}: END must be after START")
    if end_s < first_s or start_s > last_s:
        raise fail(
            f"--window {start_s:g} {end_s:g}: outside the run's recorded time {first_s:g}-{last_s:g} s"
        )


def exit_error(err: Exception) -> typer.Exit:
    """The one-line exit for a :class:`ConfigError` (or another expected error) raised by a command."""
    return fail(str(err).splitlines()[0] if str(err) else type(err).__name__)


def check_display() -> None:
    """``--gui`` needs a display to open sumo-gui on (X11 or Wayland on Linux)."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise fail("--gui: no display to open sumo-gui on (DISPLAY is not set); run without --gui")
