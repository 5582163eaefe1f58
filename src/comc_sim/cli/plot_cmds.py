"""``comc plot trajectories|contour``: the figures of one run folder."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from comc_sim.cli.app import fail, plot_app

COLOUR_BY = ("role", "speed")
"""How trajectories may be coloured."""

SOURCES = ("trajectories", "loops")
"""Where a speed contour may come from."""


def _run_dir(run_dir: Path) -> Path:
    """Check that ``run_dir`` holds a finished run."""
    if not (run_dir / "summary.json").exists():
        raise fail(f"{run_dir}: not a finished run directory (no summary.json)")
    return run_dir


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
    import pandas as pd

    from comc_sim.plots.runs import plot_trajectories, run_marks, run_title

    run_dir = _run_dir(run_dir)
    traj = pd.read_parquet(run_dir / "trajectories.parquet")
    if window is None:
        end_s = float(traj["time_s"].max()) if len(traj) else 300.0
        window = (max(0.0, end_s - 300.0), end_s)
    if window[1] <= window[0]:
        raise fail(f"--window {window[0]:g} {window[1]:g}: END must be after START")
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
    if not (cell[0] > 0 and cell[1] > 0):
        raise fail(f"--cell {cell[0]:g} {cell[1]:g}: both must be positive (s, m)")
    import json

    import pandas as pd

    from comc_sim.plots.runs import loop_grid, plot_contour, run_title
    from comc_sim.timespace import Grid, edie_cells, mainline_samples, speed_grid

    run_dir = _run_dir(run_dir)
    title = run_title(run_dir)
    if source == "loops":
        grid = loop_grid(pd.read_parquet(run_dir / "cross_sections.parquet"))
        plot_contour(*grid, output, f"{title}: cross-section loops", "distance from the mainline entry (m)")
    else:
        scenario = json.loads((run_dir / "config.json").read_text())["scenario"]
        run = scenario["run"]
        traj = pd.read_parquet(run_dir / "trajectories.parquet")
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
