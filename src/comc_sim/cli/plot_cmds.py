"""``comc plot trajectories|contour``: the figures of one run folder."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from comc_sim.cli.app import fail, plot_app
from comc_sim.cli.checks import check_image, check_window
from comc_sim.config import ConfigError

if TYPE_CHECKING:
    import pandas as pd

COLOUR_BY = ("role", "speed")
"""How trajectories may be coloured."""

SOURCES = ("trajectories", "loops")
"""Where a speed contour may come from."""


def _run_dir(run_dir: Path) -> Path:
    """Check that ``run_dir`` holds a finished run with a readable ``summary.json``."""
    from comc_sim.sim.run_files import read_summary

    if not (run_dir / "summary.json").exists():
        raise fail(f"{run_dir}: not a finished run directory (no summary.json)")
    try:
        read_summary(run_dir / "summary.json")
    except ConfigError as err:
        raise fail(str(err)) from None
    return run_dir


def _table(path: Path, columns: list[str] | None = None) -> pd.DataFrame:
    """A run table, or a one-line error naming the missing or unreadable file."""
    from comc_sim.sim.run_files import read_table

    try:
        return read_table(path, columns)
    except ConfigError as err:
        raise fail(str(err)) from None


@plot_app.command("trajectories")
def plot_trajectories_cmd(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by comc run.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG file to write.")],
    window: Annotated[
        tuple[float, float] | None, typer.Option(help="START END in s (default: the last 5 minutes).")
    ] = None,
    colour_by: Annotated[
        str, typer.Option("--colour-by", help="role (mainline, ramp, F, platoons) or speed.")
    ] = "role",
) -> None:
    """Fig. 7-style time-space diagram with SC, WP, MP, EM, F, the platoons and a shock front."""
    if colour_by not in COLOUR_BY:
        raise fail(f"--colour-by {colour_by!r}: allowed {', '.join(COLOUR_BY)}")
    from comc_sim.plots.runs import plot_trajectories, run_marks, run_title

    check_image(output)
    run_dir = _run_dir(run_dir)
    path = run_dir / "trajectories.parquet"
    traj = _table(path)
    if traj.empty:
        raise fail(f"{path}: no trajectory samples to draw")
    first_s, last_s = float(traj["time_s"].min()), float(traj["time_s"].max())
    if window is None:
        window = (max(first_s, last_s - 300.0), last_s)
    check_window(window, first_s, last_s)
    title = f"{run_title(run_dir)}: {window[0]:g}-{window[1]:g} s"
    plot_trajectories(traj, window, output, title=title, marks=run_marks(run_dir), colour_by=colour_by)
    print(f"wrote {output}")


@plot_app.command("contour")
def plot_contour_cmd(
    run_dir: Annotated[Path, typer.Argument(help="A run directory written by comc run.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG file to write.")],
    source: Annotated[
        str, typer.Option(help="trajectories (Edie cells) or loops (the cross-section detectors).")
    ] = "trajectories",
    cell: Annotated[
        tuple[float, float], typer.Option(help="Edie cell: SECONDS METRES (trajectories only).")
    ] = (30.0, 50.0),
) -> None:
    """Fig. 9-style mainline speed contour: Edie's speeds from the trajectories, or the loops' means."""
    if source not in SOURCES:
        raise fail(f"--source {source!r}: allowed {', '.join(SOURCES)}")
    if not (cell[0] > 0 and cell[1] > 0):  # NaN fails too
        raise fail(f"--cell {cell[0]:g} {cell[1]:g}: both must be positive (s, m)")
    from comc_sim.plots.runs import loop_grid, plot_contour, run_title
    from comc_sim.sim.timespace import Grid, edie_cells, mainline_samples, speed_grid

    check_image(output)
    run_dir = _run_dir(run_dir)
    title = run_title(run_dir)
    if source == "loops":
        path = run_dir / "cross_sections.parquet"
        cs = _table(path)
        if cs.empty:
            raise fail(f"{path}: no cross-section intervals to draw")
        grid = loop_grid(cs)
        plot_contour(*grid, output, f"{title}: cross-section loops", "distance from the mainline entry (m)")
    else:
        from comc_sim.sim.run_files import read_json_object

        try:
            run = read_json_object(run_dir / "config.json")["scenario"]["run"]
        except ConfigError as err:
            raise fail(str(err)) from None
        path = run_dir / "trajectories.parquet"
        traj = _table(path, ["time_s", "veh", "x_m", "edge", "lane_index"])
        if traj.empty:
            raise fail(f"{path}: no trajectory samples to draw")
        cells = Grid.regular(
            0.0,
            float(run["duration_s"]),
            float(run["trajectory_from_m"]),
            float(run["trajectory_to_m"]),
            *cell,
        )
        edie = edie_cells(mainline_samples(traj), cells, float(run["trajectory_period_s"]))
        label = f"{title}: Edie speeds, {cell[0]:g} s x {cell[1]:g} m cells"
        plot_contour(*speed_grid(edie), output, label, "position relative to MP (m)")
    print(f"wrote {output}")
