"""``comc batch``, ``comc report`` and ``comc reproduce``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from comc_sim.cli.app import app, fail
from comc_sim.cli.checks import check_jobs, check_out_dir
from comc_sim.config import ConfigError

JobsOption = Annotated[
    int | None, typer.Option("--jobs", "-j", help="Worker processes (default: the number of cores).")
]
SchedulerOption = Annotated[
    str | None, typer.Option("--scheduler", help="Address of an existing Dask scheduler (tcp://host:port).")
]
INTERRUPTED_EXIT = 130
"""Exit status after Ctrl-C (128 + SIGINT), as a shell reports it."""
ProgressOption = Annotated[bool, typer.Option(help="Show a progress bar.")]
SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="Set a scenario key in every run: section.key=value (repeatable), e.g. demand.cav_share=0.4.",
    ),
]
VerboseOption = Annotated[
    bool, typer.Option("--verbose", help="Show SUMO's own warnings live (they are in each run's sumo.log).")
]


def _run(
    spec_path: Path | str,
    out: Path,
    jobs: int | None,
    scheduler: str | None,
    progress: bool,
    verbose: bool = False,
    assignments: list[str] | None = None,
) -> bool:
    """Run a batch spec into ``out``; print what failed; True when every run succeeded."""
    from comc_sim.corridor.scenario import parse_override
    from comc_sim.experiments.batch import BatchInterruptedError, check_scheduler, run_batch
    from comc_sim.experiments.spec import load_spec

    check_jobs(jobs)
    try:
        spec = load_spec(spec_path)
        if assignments:
            spec = spec.with_overrides([parse_override(text) for text in assignments])
        check_out_dir(out)
        if scheduler is not None:
            check_scheduler(scheduler)
        result = run_batch(spec, out, jobs=jobs, scheduler=scheduler, progress=progress, verbose=verbose)
    except ConfigError as err:
        raise fail(str(err)) from err
    except BatchInterruptedError as stop:
        typer.echo(f"{out}: {stop}; run the same command again to resume", err=True)
        raise typer.Exit(INTERRUPTED_EXIT) from None
    typer.echo(
        f"{out}: {len(result.done)} runs done, {len(result.skipped)} already complete, "
        f"{len(result.failed)} failed"
    )
    if result.warnings:
        counts = ", ".join(f"{count} {kind}" for kind, count in result.warnings.items())
        typer.echo(f"SUMO warnings: {counts} (each run's sumo.log; --verbose shows them live)")
    for key, error in result.failed.items():
        typer.echo(f"  failed {key}: {error}", err=True)
    return result.ok


def _report(out: Path) -> Path:
    from comc_sim.experiments.report import write_report

    try:
        report = write_report(out)
    except (FileNotFoundError, ConfigError) as err:
        raise fail(str(err)) from err
    typer.echo(f"wrote {report}")
    return report


@app.command("batch")
def batch_cmd(
    spec: Annotated[
        str, typer.Argument(help="Batch TOML (scenarios, controllers, seeds, axes) or a built-in experiment.")
    ],
    out: Annotated[Path | None, typer.Option("--out", help="Batch folder (default runs/batch-SPEC).")] = None,
    jobs: JobsOption = None,
    scheduler: SchedulerOption = None,
    progress: ProgressOption = True,
    verbose: VerboseOption = False,
    assignments: SetOption = None,
) -> None:
    """Run a grid of scenarios x axes x controllers x seeds; rerunning resumes where it stopped."""
    folder = out or Path("runs") / f"batch-{Path(spec).stem}"
    ok = _run(spec, folder, jobs, scheduler, progress, verbose, assignments)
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
    verbose: VerboseOption = False,
) -> None:
    """The paper's experiment (batch + report) in one command; ``--quick`` is a reduced default."""
    from comc_sim.experiments.spec import builtin_spec

    check_jobs(jobs)
    name = "quick" if quick else "paper"
    folder = out or Path("runs") / ("reproduce-quick" if quick else "reproduce-paper")
    ok = _run(builtin_spec(name), folder, jobs or os.cpu_count(), scheduler, progress, verbose)
    _report(folder)
    if not ok:
        raise typer.Exit(1)


@app.command("regenerate")
def regenerate_cmd(
    only: Annotated[
        list[str] | None,
        typer.Option("--only", help="Rebuild this results folder and those made from it (repeatable)."),
    ] = None,
    fresh: Annotated[
        bool, typer.Option("--fresh", help="Rerun the chosen steps' runs too (after a change of the code).")
    ] = False,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="Print the plan only.")] = False,
    jobs: JobsOption = None,
) -> None:
    """Rebuild every results folder in dependency order; resumable (the same command goes on)."""
    from comc_sim.experiments.regenerate import regenerate
    from comc_sim.experiments.steps import Context

    check_jobs(jobs)
    root = Path.cwd()
    if not (root / "experiments").is_dir() or not (root / "results").is_dir():
        raise fail(f"{root}: not the repository's root (it holds experiments/ and results/)")
    try:
        ran = regenerate(Context(root, jobs or os.cpu_count() or 1), only or (), fresh, dry_run, typer.echo)
    except ConfigError as err:
        raise fail(str(err)) from err
    except RuntimeError as err:
        typer.echo(f"comc regenerate stopped: {err}; run the same command again to resume", err=True)
        raise typer.Exit(1) from None
    except KeyboardInterrupt:
        typer.echo("comc regenerate interrupted; run the same command again to resume", err=True)
        raise typer.Exit(INTERRUPTED_EXIT) from None
    if not dry_run:
        typer.echo(f"regenerated: {', '.join(ran) if ran else 'nothing (every step was done)'}")
