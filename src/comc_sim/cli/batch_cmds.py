"""``comc batch``, ``comc report`` and ``comc reproduce``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from comc_sim.cli.app import app, fail
from comc_sim.config import ConfigError

JobsOption = Annotated[
    int | None, typer.Option("--jobs", "-j", help="Worker processes (default: the number of cores).")
]
SchedulerOption = Annotated[
    str | None, typer.Option("--scheduler", help="Address of an existing Dask scheduler (tcp://host:port).")
]
ProgressOption = Annotated[bool, typer.Option(help="Show a progress bar.")]


def _run(spec_path: Path, out: Path, jobs: int | None, scheduler: str | None, progress: bool) -> bool:
    """Run a batch spec into ``out``; print what failed; True when every run succeeded."""
    from comc_sim.batch import load_spec, run_batch

    if jobs is not None and jobs < 1:
        raise fail(f"--jobs {jobs}: must be at least 1")
    try:
        spec = load_spec(spec_path)
        result = run_batch(spec, out, jobs=jobs, scheduler=scheduler, progress=progress)
    except ConfigError as err:
        raise fail(str(err)) from err
    typer.echo(
        f"{out}: {len(result.done)} runs done, {len(result.skipped)} already complete, "
        f"{len(result.failed)} failed"
    )
    for key, error in result.failed.items():
        typer.echo(f"  failed {key}: {error}", err=True)
    return result.ok


def _report(out: Path) -> Path:
    from comc_sim.report import write_report

    try:
        report = write_report(out)
    except FileNotFoundError as err:
        raise fail(str(err)) from err
    typer.echo(f"wrote {report}")
    return report


@app.command("batch")
def batch_cmd(
    spec: Annotated[Path, typer.Argument(help="Batch TOML: scenarios, controllers, seeds, duration_s.")],
    out: Annotated[Path | None, typer.Option("--out", help="Batch folder (default runs/batch-SPEC).")] = None,
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
    progress: ProgressOption = True,
) -> None:
    """Run a grid of scenarios x controllers x seeds; rerunning resumes where it stopped."""
    ok = _run(spec, out or Path("runs") / f"batch-{spec.stem}", jobs, scheduler, progress)
    if not ok:
        raise typer.Exit(1)


@app.command("report")
def report_cmd(batch_dir: Annotated[Path, typer.Argument(help="A batch folder.")]) -> None:
    """Tables V and VI (CSV and Markdown), Figs. 5-9 and report.md for a batch folder."""
    if not batch_dir.is_dir():
        raise fail(f"{batch_dir}: no such batch folder")
    _report(batch_dir)


@app.command("reproduce")
def reproduce_cmd(
    quick: Annotated[
        bool, typer.Option("--quick", help="1A and 2C, 2 seeds, 1800 s: a few minutes on two cores.")
    ] = False,
    out: Annotated[Path | None, typer.Option("--out", help="Batch folder.")] = None,
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
    progress: ProgressOption = True,
) -> None:
    """The paper's experiment (batch + report) in one command; ``--quick`` is a reduced default."""
    from comc_sim.batch import builtin_spec

    name = "quick-batch" if quick else "paper-batch"
    folder = out or Path("runs") / ("reproduce-quick" if quick else "reproduce-paper")
    ok = _run(builtin_spec(name), folder, jobs or os.cpu_count(), scheduler, progress)
    _report(folder)
    if not ok:
        raise typer.Exit(1)
