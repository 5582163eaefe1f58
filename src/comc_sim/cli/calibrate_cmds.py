"""``comc calibrate`` and ``comc map``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from comc_sim.cli.app import app, fail
from comc_sim.config import ConfigError


@app.command("calibrate")
def calibrate_cmd(
    spec: Annotated[Path, typer.Argument(help="Calibration TOML (e.g. experiments/calibration.toml).")],
    out: Annotated[
        Path | None, typer.Option("--out", help="Study folder (default runs/calibrate-SPEC).")
    ] = None,
    profile_out: Annotated[
        Path | None,
        typer.Option("--profile-out", help="Where to write the best profile (default OUT/NAME.toml)."),
    ] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Worker processes per trial.")] = 2,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """Fit the base case's driver behaviour to the paper's base case; rerunning resumes the study."""
    from comc_sim.experiments.calibrate import calibrate, load_calibration_spec

    if jobs < 1:
        raise fail(f"--jobs {jobs}: must be at least 1")
    try:
        calibration = load_calibration_spec(spec)
    except ConfigError as err:
        raise fail(str(err)) from err
    folder = out or Path("runs") / f"calibrate-{spec.stem}"
    result = calibrate(calibration, folder, jobs=jobs, progress=progress, profile_out=profile_out)
    values = ", ".join(f"{k} = {v:g}" for k, v in result.chosen_values.items())
    row = result.trials.set_index("trial").loc[result.chosen_trial]
    objectives = f"ramp {row['ramp']:.4f}, mainline {row['mainline']:.4f}"
    typer.echo(f"chosen trial #{result.chosen_trial} ({objectives}): {values}")
    for path in result.files:
        typer.echo(f"wrote {path}")


@app.command("map")
def map_cmd(
    spec: Annotated[Path, typer.Argument(help="Benefit-map TOML (e.g. experiments/benefit-map.toml).")],
    out: Annotated[Path | None, typer.Option("--out", help="Map folder (default runs/map-SPEC).")] = None,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Worker processes.")] = 2,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    run: Annotated[
        bool, typer.Option(help="Run what is missing (--no-run: only aggregate what is done).")
    ] = True,
) -> None:
    """Base against CoMC over a demand grid, per profile: CSV and heatmap; rerunning resumes."""
    from comc_sim.experiments.benefit_map import load_map_spec, run_map

    if jobs < 1:
        raise fail(f"--jobs {jobs}: must be at least 1")
    try:
        map_spec = load_map_spec(spec)
    except ConfigError as err:
        raise fail(str(err)) from err
    folder = out or Path("runs") / f"map-{spec.stem}"
    for path in run_map(map_spec, folder, jobs=jobs, progress=progress, run=run):
        typer.echo(f"wrote {path}")
