"""Long-lived worker processes, each running one task at a time and many tasks in turn.

A batch's workers import SUMO, pandas and the controllers once, not once per run. Unlike
:class:`concurrent.futures.ProcessPoolExecutor`, whose pool breaks as a whole when one worker
dies and cannot say which task killed it, the parent here knows what every worker is running: a
worker that dies (a crash inside SUMO, the OOM killer, kill -9) fails that one task, is replaced
by a fresh process, and the other tasks go on.
"""

from __future__ import annotations

import multiprocessing
from collections import deque
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from typing import Any

STOP_TIMEOUT_S = 5.0
"""How long (s) a stopped worker may take to exit before it is killed."""


@dataclass(frozen=True)
class WorkerDied:
    """A worker process ended while it ran a task (its exit code; negative: killed by that signal)."""

    pid: int
    exitcode: int | None

    def __str__(self) -> str:
        if self.exitcode is not None and self.exitcode < 0:
            return f"worker {self.pid} killed by signal {-self.exitcode}"
        return f"worker {self.pid} exited with status {self.exitcode}"


@dataclass
class _Worker:
    process: BaseProcess
    conn: Connection
    index: int | None = None
    """Index of the task it runs; None when idle."""


def _serve(conn: Connection, fn: Callable[..., Any], initializer: Callable[[], None] | None) -> None:
    """A worker's life: run ``fn(*args)`` for every ``args`` received, until None or the pipe closes."""
    if initializer is not None:
        initializer()
    while True:
        try:
            args = conn.recv()
        except EOFError:
            return
        if args is None:
            return
        conn.send(fn(*args))


def imap_unordered(
    fn: Callable[..., Any],
    calls: Sequence[tuple[Any, ...]],
    jobs: int,
    initializer: Callable[[], None] | None = None,
) -> Generator[tuple[int, Any]]:
    """Yield ``(i, fn(*calls[i]))`` as each call finishes, ``jobs`` worker processes at a time.

    ``fn`` and ``initializer`` must be importable module-level functions (workers are spawned). A call
    whose worker dies yields ``(i, WorkerDied(...))`` and a new worker takes the next call. If the
    consumer stops (or an exception such as KeyboardInterrupt is raised while waiting) every worker
    is terminated at once and nothing more is started.
    """
    context = multiprocessing.get_context("spawn")
    todo = deque(range(len(calls)))
    workers: list[_Worker] = []

    def start() -> _Worker:
        ours, theirs = context.Pipe()
        process = context.Process(target=_serve, args=(theirs, fn, initializer), daemon=True)
        process.start()
        theirs.close()
        return _Worker(process, ours)

    try:
        while todo or any(w.index is not None for w in workers):
            while todo and len(workers) < jobs:
                workers.append(start())
            for slot, worker in enumerate(workers):
                if worker.index is None and todo:
                    if not worker.process.is_alive():  # it died after its last answer
                        worker.conn.close()
                        workers[slot] = worker = start()
                    worker.index = todo.popleft()
                    try:
                        worker.conn.send(calls[worker.index])
                    except OSError:  # it died just now, before starting the call: retry it elsewhere
                        todo.appendleft(worker.index)
                        worker.index = None
            busy = [w for w in workers if w.index is not None]
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for worker in busy:
                index = worker.index
                assert index is not None
                if worker.conn in ready:
                    try:
                        outcome: Any = worker.conn.recv()
                    except (EOFError, OSError):  # it died before it could answer (or mid-answer)
                        outcome = None
                    if outcome is not None:
                        worker.index = None
                        yield index, outcome
                        continue
                elif worker.process.sentinel not in ready:
                    continue
                worker.process.join()
                yield index, WorkerDied(worker.process.pid or 0, worker.process.exitcode)
                worker.conn.close()
                if todo:
                    workers[workers.index(worker)] = start()
                else:
                    workers.remove(worker)
        for worker in workers:
            worker.conn.send(None)
        for worker in workers:
            worker.process.join(STOP_TIMEOUT_S)
    except BaseException:  # Ctrl-C, or the consumer stopped: stop every worker now
        stop(workers)
        raise
    finally:
        for worker in workers:
            worker.conn.close()


def stop(workers: list[_Worker]) -> None:
    """Terminate the workers (SIGTERM), then kill any that outlive :data:`STOP_TIMEOUT_S`."""
    for worker in workers:
        worker.process.terminate()
    for worker in workers:
        worker.process.join(STOP_TIMEOUT_S)
        if worker.process.is_alive():
            worker.process.kill()
            worker.process.join()
