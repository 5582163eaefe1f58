"""Experiment batches: a spec's grid of runs (:mod:`.spec`) on long-lived worker processes.

Nothing is lost when a batch is interrupted: each run works in a hidden ``.KEY.partial`` folder
that is renamed to ``runs/KEY`` (an atomic rename) only after every file has been written, so a
batch killed at any moment (Ctrl-C, kill -9, power cut) resumes where it was: completed runs are
skipped, partial ones are redone. A run that fails is recorded in ``failed/KEY.json`` with its
error and the batch goes on.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import threading
import traceback
from collections.abc import Generator
from contextlib import closing
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from comc_sim.config import ConfigError
from comc_sim.experiments.spec import BatchSpec, RunTask
from comc_sim.experiments.worker_pool import WorkerDied, imap_unordered

RUNS_DIR = "runs"
"""Sub-folder of a batch with one folder per completed run."""

FAILED_DIR = "failed"
"""Sub-folder of a batch with one JSON record per failed run."""

DASK_CONNECT_TIMEOUT_S = 5.0
"""How long (s) a batch waits for a Dask scheduler to answer before it gives up."""

RAW_SUMO_OUTPUTS = ("sumo_fcd.parquet", "sumo_passages.parquet", "net-build")
"""Large raw SUMO files a batch run does not keep (the derived tables hold what the report needs;
``sumo.sumocfg`` in the run folder regenerates them)."""


def check_scheduler(address: str) -> None:
    """A Dask scheduler answers at ``address`` within :data:`DASK_CONNECT_TIMEOUT_S`."""
    try:
        from distributed import Client
    except ImportError as err:  # pragma: no cover - depends on the optional extra
        raise ConfigError("--scheduler needs the optional Dask extra: pip install 'comc-sim[dask]'") from err
    try:
        with Client(address, timeout=DASK_CONNECT_TIMEOUT_S):  # type: ignore[no-untyped-call]
            pass
    except (ValueError, TypeError) as err:
        raise ConfigError(
            f"--scheduler {address}: not a scheduler address ({err}); give tcp://HOST:PORT"
        ) from err
    except (OSError, TimeoutError) as err:
        raise ConfigError(
            f"--scheduler {address}: no Dask scheduler answered within {DASK_CONNECT_TIMEOUT_S:g} s "
            f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else 'no reply'})"
        ) from err


# ---- one run, in a worker process ----------------------------------------------------------------
def run_folder(batch_dir: Path, task: RunTask) -> Path:
    """Where a completed run lives."""
    return batch_dir / RUNS_DIR / task.key


def is_complete(batch_dir: Path, task: RunTask) -> bool:
    """A run is complete once its folder has been renamed into place (it then holds summary.json)."""
    return (run_folder(batch_dir, task) / "summary.json").is_file()


def run_task(task: RunTask, batch_dir: str, verbose: bool = False) -> dict[str, Any]:
    """Run one task into its folder (atomic rename on success); never raises for a failed run.

    ``verbose`` shows SUMO's own warnings live; they are in the run's ``sumo.log`` always.
    """
    from comc_sim.controllers import CONTROLLERS
    from comc_sim.corridor.scenario import load_scenario
    from comc_sim.sim.runner import simulate

    root = Path(batch_dir)
    final = run_folder(root, task)
    if is_complete(root, task):
        return {"key": task.key, "status": "skipped"}
    partial = root / RUNS_DIR / f".{task.key}.partial-{os.getpid()}"
    failed_record = root / FAILED_DIR / f"{task.key}.json"
    shutil.rmtree(partial, ignore_errors=True)
    try:
        name = task.label if task.axes else None  # the scenario under its axes' values
        scenario = load_scenario(task.scenario, task.behaviour or None, task.overrides, name)
        if task.duration_s > 0:
            scenario = scenario.with_duration(task.duration_s)
        controller = CONTROLLERS[task.controller](scenario, task.seed)
        summary = simulate(scenario, controller, task.seed, partial, verbose=verbose)
        if not task.keep_raw:
            for name in RAW_SUMO_OUTPUTS:
                target = partial / name
                if target.is_dir():
                    shutil.rmtree(target)
                else:
                    target.unlink(missing_ok=True)
        (partial / "task.json").write_text(json.dumps(asdict(task), indent=2) + "\n")
        if final.exists():  # left by a crash between two renames of an earlier attempt
            shutil.rmtree(final)
        os.replace(partial, final)
        failed_record.unlink(missing_ok=True)
        warnings = summary.get("sumo_warnings", {})
        return {
            "key": task.key,
            "status": "done",
            "wall_s": summary.get("wall_s"),
            "warnings": warnings,
            "worker_pid": os.getpid(),
        }
    except Exception as err:  # a failed run is a result: record it, let the batch go on
        shutil.rmtree(partial, ignore_errors=True)
        failed_record.parent.mkdir(parents=True, exist_ok=True)
        record = {"key": task.key, "task": asdict(task), "error": f"{type(err).__name__}: {err}"}
        record["traceback"] = traceback.format_exc()
        failed_record.write_text(json.dumps(record, indent=2) + "\n")
        return {"key": task.key, "status": "failed", "error": record["error"]}


# ---- the batch ---------------------------------------------------------------------------------
class BatchInterruptedError(Exception):
    """The batch was stopped by SIGINT (Ctrl-C): its workers are stopped, its partial runs removed."""

    def __init__(self, complete: int, total: int) -> None:
        super().__init__(f"interrupted: {complete} of {total} runs complete")
        self.complete = complete
        self.total = total


@dataclass
class BatchResult:
    """What a batch did: how many runs were done, skipped (already complete) and failed."""

    done: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    warnings: dict[str, int] = field(default_factory=dict)
    """SUMO warnings by kind over the runs done (each run's ``sumo.log`` has them)."""

    @property
    def ok(self) -> bool:
        """True when no run failed."""
        return not self.failed


def prepare(batch_dir: Path, spec: BatchSpec) -> list[RunTask]:
    """Create the batch folder, write the resolved spec, clear partial runs; return the runs to do.

    A completed run is kept only if it was made with this spec's settings (its ``task.json``):
    a batch folder never mixes runs of two settings under one key.
    """
    tasks = spec.tasks()
    for task in tasks:
        check_made_alike(batch_dir, task)
    (batch_dir / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    (batch_dir / "batch.json").write_text(json.dumps(asdict(spec), indent=2) + "\n")
    remove_partial_runs(batch_dir)
    return tasks


MADE_WITH = ("duration_s", "overrides")
"""A completed run's settings that its key does not show (scenario, behaviour, axes, controller and
seed are in the key)."""


def check_made_alike(batch_dir: Path, task: RunTask) -> None:
    """Refuse a completed run of ``task``'s key that was made with other settings.

    A horizon of 0 is the scenario's own: a run made for 7200 s of a 7200 s scenario is made alike
    (a spec without ``duration_s`` may reuse another's runs of the same horizon).
    """
    stored_path = run_folder(batch_dir, task) / "task.json"
    if not is_complete(batch_dir, task) or not stored_path.is_file():
        return
    stored = json.loads(stored_path.read_text())
    wanted = json.loads(json.dumps(asdict(task)))
    for name in MADE_WITH:
        have = stored.get(name, wanted[name] if name == "duration_s" else [])
        if have == wanted[name]:
            continue
        if name == "duration_s" and _horizon_s(task, have) == _horizon_s(task, wanted[name]):
            continue
        raise ConfigError(
            f"{stored_path.parent}: made with {name} = {stored.get(name)!r}, this batch asks for "
            f"{wanted[name]!r}; give the batch another --out (or remove that run folder)"
        )


def _horizon_s(task: RunTask, duration_s: float) -> float:
    """A run's horizon: ``duration_s``, or the scenario's own for 0."""
    if duration_s > 0:
        return float(duration_s)
    from comc_sim.corridor.scenario import load_scenario

    return load_scenario(task.scenario, task.behaviour or None, task.overrides).run.duration_s


def remove_partial_runs(batch_dir: Path) -> None:
    """Delete the hidden folders of runs that did not finish."""
    for partial in (batch_dir / RUNS_DIR).glob(".*.partial-*"):
        shutil.rmtree(partial, ignore_errors=True)


def run_batch(
    spec: BatchSpec,
    batch_dir: Path,
    jobs: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    verbose: bool = False,
) -> BatchResult:
    """Run every task not yet complete, ``jobs`` processes at a time (or on a Dask cluster).

    SIGINT (Ctrl-C) stops the workers at once and raises :class:`BatchInterruptedError`; completed runs
    stay, partial ones are removed, and running the same batch again resumes it.
    """
    tasks = spec.tasks()
    try:
        return _run_tasks(spec, batch_dir, jobs, scheduler, progress, verbose)
    except KeyboardInterrupt:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C waits for the clean-up
        try:
            remove_partial_runs(batch_dir)
            complete = sum(is_complete(batch_dir, task) for task in tasks)
        finally:
            signal.signal(signal.SIGINT, previous)
        raise BatchInterruptedError(complete, len(tasks)) from None


def _run_tasks(
    spec: BatchSpec, batch_dir: Path, jobs: int | None, scheduler: str | None, progress: bool, verbose: bool
) -> BatchResult:
    tasks = prepare(batch_dir, spec)
    result = BatchResult()
    todo = []
    for task in tasks:
        if is_complete(batch_dir, task):
            result.skipped.append(task.key)
        else:
            todo.append(task)
    outcomes = (
        _on_dask(todo, batch_dir, scheduler, verbose)
        if scheduler is not None
        else run_on_processes(todo, batch_dir, jobs or os.cpu_count() or 1, verbose)
    )
    bar = tqdm(total=len(tasks), initial=len(result.skipped), unit="run", disable=not progress)
    with closing(outcomes), bar:
        bar.set_postfix(failed=0)
        for outcome in outcomes:
            status = outcome["status"]
            if status == "failed":
                result.failed[outcome["key"]] = outcome["error"]
            elif status == "skipped":
                result.skipped.append(outcome["key"])
            else:
                result.done.append(outcome["key"])
                for kind, count in outcome.get("warnings", {}).items():
                    result.warnings[kind] = result.warnings.get(kind, 0) + count
            bar.update(1)
            bar.set_postfix(failed=len(result.failed))
    (batch_dir / "batch-status.json").write_text(json.dumps(asdict(result), indent=2) + "\n")
    return result


def _init_worker() -> None:
    """Worker initialiser: Ctrl-C reaches the whole process group, but the parent alone acts on it.

    tqdm gets a thread lock: its default lock is a named semaphore, which a worker stopped by the
    parent would leave behind (and Python's resource tracker would warn about).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    tqdm.set_lock(threading.RLock())


def run_on_processes(
    tasks: list[RunTask], batch_dir: Path, jobs: int, verbose: bool = False
) -> Generator[dict[str, Any]]:
    """Run the tasks on ``jobs`` long-lived worker processes (libsumo allows one simulation per process).

    A worker runs one task at a time and many in turn (:mod:`comc_sim.experiments.worker_pool`); libsumo is
    started and closed within each run, so no SUMO state passes from one run to the next. A run whose
    worker dies is recorded in ``failed/KEY.json`` and a fresh worker takes the next run.
    """
    if not tasks:
        return
    calls = [(task, str(batch_dir), verbose) for task in tasks]
    for index, outcome in imap_unordered(run_task, calls, min(jobs, len(tasks)), _init_worker):
        if isinstance(outcome, WorkerDied):
            yield _record_death(batch_dir, tasks[index], outcome)
        else:
            yield outcome


def _record_death(batch_dir: Path, task: RunTask, death: WorkerDied) -> dict[str, Any]:
    """Record a run whose worker process died in ``failed/KEY.json``, removing its partial folder."""
    shutil.rmtree(batch_dir / RUNS_DIR / f".{task.key}.partial-{death.pid}", ignore_errors=True)
    error = f"worker died: {death}"
    record = {"key": task.key, "task": asdict(task), "error": error}
    failed_record = batch_dir / FAILED_DIR / f"{task.key}.json"
    failed_record.parent.mkdir(parents=True, exist_ok=True)
    failed_record.write_text(json.dumps(record, indent=2) + "\n")
    return {"key": task.key, "status": "failed", "error": error}


def _on_dask(
    tasks: list[RunTask], batch_dir: Path, address: str, verbose: bool = False
) -> Generator[dict[str, Any]]:
    """The same runs on an existing Dask distributed cluster (workers need one thread each)."""
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as err:  # pragma: no cover - depends on the optional extra
        raise ConfigError("--scheduler needs the optional Dask extra: pip install 'comc-sim[dask]'") from err
    if not tasks:
        return
    with Client(address) as client:  # type: ignore[no-untyped-call]
        futures = [
            client.submit(run_task, task, str(batch_dir), verbose, key=f"comc-{task.key}", pure=False)
            for task in tasks
        ]
        try:
            for future in dask_completed(futures):  # type: ignore[no-untyped-call]
                yield future.result()
        except BaseException:  # Ctrl-C: start nothing more on the cluster
            client.cancel(futures)
            raise
