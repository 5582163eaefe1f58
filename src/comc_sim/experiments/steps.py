"""The parts ``comc regenerate`` is made of: where it works, its actions and its steps.

An action is a command line (run as a subprocess, printed as typed) or a small Python action that
says what it does (copy a report into a results folder, reuse another batch's runs). A step is one
results folder: its actions and the steps whose results it is made from.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

WORK_DIR = Path("runs") / "regenerate"
"""Where the steps' batches run and their stamps are kept (relative to the repository)."""

RESULTS_DIR = Path("results")
"""The committed results (relative to the repository)."""

REQUEST_FILE = "request.json"
"""The regeneration under way (its --only and --fresh): the same request again resumes it."""

PUBLISHED_SUFFIXES = (".csv", ".md", ".png", ".json", ".toml")
"""The files of a batch or study folder that a results folder keeps (not runs/ or failed/)."""

BATCH_RUNS_FAILED = 1
"""``comc batch``'s exit status when every run ended and some failed: a result, not a stop."""

Action = tuple[str, ...] | Callable[["Context"], None]
"""A command line (run as a subprocess) or a Python action with its own description."""


@dataclass(frozen=True)
class Context:
    """Where a regeneration runs: the repository, the work folder and the batches' worker count."""

    root: Path
    jobs: int

    @property
    def work(self) -> Path:
        """The steps' working folder."""
        return self.root / WORK_DIR

    @property
    def results(self) -> Path:
        """The results folders."""
        return self.root / RESULTS_DIR


@dataclass(frozen=True)
class Publish:
    """Copy a working folder's report files into a results folder (its README is written apart)."""

    source: str
    """Folder under the work folder."""
    target: str
    """Results folder name."""
    only: tuple[str, ...] = ()
    """File names to keep (all of :data:`PUBLISHED_SUFFIXES` when empty)."""

    def __call__(self, ctx: Context) -> None:
        """Copy the files (a file named in :attr:`only` must be there)."""
        source, target = ctx.work / self.source, ctx.results / self.target
        target.mkdir(parents=True, exist_ok=True)
        missing = [name for name in self.only if not (source / name).is_file()]
        if missing:
            raise RuntimeError(f"{source} holds no {', '.join(missing)}")
        for path in sorted(source.iterdir()):
            wanted = path.name in self.only if self.only else path.suffix in PUBLISHED_SUFFIXES
            if path.is_file() and wanted and path.name != "README.md":
                shutil.copy2(path, target / path.name)

    def __str__(self) -> str:
        files = ", ".join(self.only) if self.only else "the report's files"
        return f"copy {files} of {WORK_DIR / self.source} to {RESULTS_DIR / self.target}/"


@dataclass(frozen=True)
class Copy:
    """Copy a file of the repository (the spec an experiment was made from) into a results folder."""

    source: str
    target: str

    def __call__(self, ctx: Context) -> None:
        """Copy the file."""
        shutil.copy2(ctx.root / self.source, ctx.results / self.target / Path(self.source).name)

    def __str__(self) -> str:
        return f"copy {self.source} to {RESULTS_DIR / self.target}/"


@dataclass(frozen=True)
class Reuse:
    """Link the completed runs one batch shares with another (same key: same scenario, code and seed)."""

    source: str
    target: str
    pattern: str
    """Run folder names to reuse (a glob)."""

    def __call__(self, ctx: Context) -> None:
        """Link the runs not yet in the target batch."""
        runs = ctx.work / self.target / "runs"
        runs.mkdir(parents=True, exist_ok=True)
        for run in sorted((ctx.work / self.source / "runs").glob(self.pattern)):
            if (run / "summary.json").is_file() and not (runs / run.name).exists():
                partial = runs / f".{run.name}.partial-reuse"  # a batch clears what Ctrl-C leaves
                shutil.rmtree(partial, ignore_errors=True)
                shutil.copytree(run, partial, copy_function=_link_or_copy)
                partial.replace(runs / run.name)

    def __str__(self) -> str:
        return f"reuse the runs {self.pattern} of {WORK_DIR / self.source} in {WORK_DIR / self.target}"


def _link_or_copy(source: str, target: str) -> None:
    """Hard-link a file where the file system allows it, else copy it."""
    try:
        Path(target).hardlink_to(source)
    except OSError:
        shutil.copy2(source, target)


@dataclass(frozen=True)
class Step:
    """One results folder: what makes it, and the steps whose results it is made from."""

    name: str
    description: str
    actions: tuple[Action, ...]
    after: tuple[str, ...] = ()
    on_purpose: bool = False
    """Run only when named (``--only NAME``)."""
    notes: tuple[str, ...] = field(default=())
    """What the folder's files hold, for its README (Markdown lines)."""

    def lines(self, ctx: Context) -> list[str]:
        """The step's commands as they are run."""
        return [action_text(action, ctx) for action in self.actions]


def action_text(action: Action, ctx: Context) -> str:
    """An action as the plan prints it."""
    if isinstance(action, tuple):
        return " ".join(command_line(action, ctx))
    return str(action)


def command_line(action: tuple[str, ...], ctx: Context) -> list[str]:
    """The command line with ``{jobs}`` and ``{work}`` filled in."""
    values = {"jobs": str(ctx.jobs), "work": str(WORK_DIR)}
    return [part.format(**values) for part in action]


def batch_actions(name: str, spec: str | None = None) -> tuple[Action, ...]:
    """Run a built-in experiment into the work folder, report it, publish its report."""
    folder = f"{{work}}/{name}"
    return (
        ("comc", "batch", spec or name, "--out", folder, "--jobs", "{jobs}", "--no-progress"),
        ("comc", "report", folder),
        Publish(name, name),
    )


def map_actions(spec: str, work: str, target: str) -> tuple[Action, ...]:
    """Run (or resume) a benefit map into the work folder and publish its tables, figure and spec."""
    return (
        ("comc", "map", spec, "--out", f"{{work}}/{work}", "--jobs", "{jobs}", "--no-progress"),
        Publish(work, target, ("map.csv", "map.md", "map.png")),
        Copy(spec, target),
    )
