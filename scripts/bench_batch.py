"""Benchmark a batch's wall time against its physical limit, and (optionally) against ``--jobs 1``.

The physical limit of a batch is the sum of the bare-``sumo`` replay times of its runs (each run
folder's ``sumo.sumocfg``) divided by the jobs: what the batch would take if the runner cost nothing
beyond SUMO itself. Target: the paper batch within 1.15x of it with ``--jobs 2``. The
replays run as a batch of their own, ``--jobs`` at a time like the runs (their wall time is printed
too); on a shared machine the CPU times (the batch: this process and its workers; the replays: the
``sumo`` processes) give the ratio other users' load disturbs least. The grid is a batch spec
(``--spec``, e.g. ``experiments/paper.toml``, ``--seeds K`` keeping its first K seeds,
``--controllers`` a subset) or, without one, the small built-in grid of 1A and 2C, base and CoMC.

This virtual machine's speed drifts by up to a tenth within the half hour a paper batch and its
replays take, and a batch measured before its replays carries that drift into its ratio (the base
runs, the binary plus a fixed 0.3-0.5 s, measured 1.02x and 1.12x their replays in two batches of
the same code). With ``--twice`` the batch runs again after its replays, and the ratio of the mean
of the two batch times to the limit cancels a steady drift; each batch's own ratio is printed too.

``--paired`` measures the ratio so that the drift cancels whatever its course. It is a product of
two quotients, each of times taken over the same minutes: the batch's wall time times the jobs
over the sum of its runs' own times (``wall_s`` in their summaries: what the workers' start-up,
the hand-overs and the tail of the batch add, measured within the batch), and the runs' own times
over their replays' when each run is run again *beside* its replay: the runs again and the replays
alternate in one pool of ``--jobs`` workers, so both spread over the same stretch of time. The
sequential replays are then not run (the plain ratio is printed against the paired replays).

Per controller it also prints the median (and largest) over its runs of the control CPU over SUMO's
stepping CPU (``control_cpu_s / sumo_cpu_s`` of each run's summary; target at most 0.25).

    .venv/bin/python scripts/bench_batch.py [--spec SPEC] [--seeds K] [--controllers base,comc]
                                            [--duration S] [--jobs N] [--jobs1] [--twice | --paired]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import resource
import shutil
import statistics
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from comc_sim.corridor.network import sumo_tool
from comc_sim.experiments.batch import RUNS_DIR, run_batch, run_folder, run_task
from comc_sim.experiments.spec import BatchSpec, RunTask, load_spec
from comc_sim.experiments.worker_pool import WorkerDied, imap_unordered

TARGET_RATIO = 1.15
"""Target of the batch's wall time over its physical limit."""
TARGET_CONTROL_SHARE = 0.25
"""Target of a controller's control CPU over SUMO's stepping CPU, the median over its runs."""


def replay(run_dir: Path, scratch: Path) -> tuple[float, float]:
    """Wall and CPU time (s) of the bare ``sumo`` replaying a run folder's ``sumo.sumocfg`` (in a copy)."""
    shutil.rmtree(scratch, ignore_errors=True)
    shutil.copytree(run_dir, scratch)
    start = time.perf_counter()
    command = [sumo_tool("sumo"), "-c", "sumo.sumocfg"]
    proc = subprocess.Popen(command, cwd=scratch, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall_s = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, proc.args)
    shutil.rmtree(scratch)
    return wall_s, usage.ru_utime + usage.ru_stime


def paired_call(task: RunTask, batch_dir: Path, run_again_dir: Path, scratch: Path | None) -> float:
    """One call of the paired phase, in a worker: a run again, or (with ``scratch``) a replay.

    The task's run again goes into ``run_again_dir`` (returns its own ``wall_s``); the replay is of
    its folder in ``batch_dir`` (returns its wall time, s).
    """
    if scratch is not None:
        return replay(run_folder(batch_dir, task), scratch)[0]
    outcome = run_task(task, str(run_again_dir))
    assert outcome["status"] == "done", outcome
    return float(outcome["wall_s"])


def paired(
    spec: BatchSpec, batch_dir: Path, tmp: Path, jobs: int
) -> tuple[list[Path], list[float], list[float]]:
    """Each run of ``batch_dir`` again (into ``tmp/paired``) alternating with its replay, ``jobs`` at a time.

    Returns the new run folders, their own times and the replays' wall times, in the spec's task order.
    """
    tasks = spec.tasks()
    again = tmp / "paired"
    calls = [
        call
        for i, task in enumerate(tasks)
        for call in ((task, batch_dir, again, None), (task, batch_dir, again, tmp / f"replay-{i}"))
    ]
    runs_s, replays_s = [0.0] * len(tasks), [0.0] * len(tasks)
    for index, outcome in imap_unordered(paired_call, calls, jobs):
        if isinstance(outcome, WorkerDied):
            raise RuntimeError(f"paired phase, {tasks[index // 2].key}: {outcome}")
        (replays_s if index % 2 else runs_s)[index // 2] = outcome
    return [run_folder(again, task) for task in tasks], runs_s, replays_s


def own_s(run_dirs: list[Path]) -> float:
    """The sum of the runs' own times (s): their summaries' ``wall_s``."""
    return sum(json.loads((d / "summary.json").read_text())["wall_s"] for d in run_dirs)


def by_controller(batches: list[list[Path]], replays_s: list[float]) -> dict[str, dict[str, float]]:
    """Per controller: its runs' own wall time against their replays', and the ratio.

    A run's own time is its summary's ``wall_s``, from SUMO's start to the tables written (the
    worker's start-up left out); with the batch run twice, the mean of its two. With base runs in
    the grid, each controller's ratio is also given over the base runs' (``ratio_over_base``): the
    base run is the ``sumo`` binary's own run plus a fixed 0.3-0.5 s, so its ratio moves only with
    the machine's speed between the batch and its replays, and the quotient is what the
    controller costs beyond the base case, free of that drift. ``control_share_median`` (and
    ``_max``): its runs' control CPU over their SUMO stepping CPU (:func:`control_share`; target at
    most :data:`TARGET_CONTROL_SHARE` as the median); 0 for the base, which has no control.
    """
    sums: dict[str, list[float]] = {}
    shares: dict[str, list[float]] = {}
    for *run_dirs, replay_s in zip(*batches, replays_s, strict=True):
        controller = json.loads((run_dirs[0] / "task.json").read_text())["controller"]
        pair = sums.setdefault(controller, [0.0, 0.0])
        pair[0] += own_s(run_dirs) / len(run_dirs)
        pair[1] += replay_s
        shares.setdefault(controller, []).extend(control_share(d) for d in run_dirs)
    out: dict[str, dict[str, float]] = {
        name: {
            "runs_wall_s": round(own, 2),
            "replays_wall_s": round(bare, 2),
            "ratio": round(own / bare, 3),
            "control_share_median": round(statistics.median(shares[name]), 3),
            "control_share_max": round(max(shares[name]), 3),
        }
        for name, (own, bare) in sorted(sums.items())
    }
    if "base" in sums:  # the base run is the binary plus a fixed cost: a control for the machine's drift
        base_own, base_bare = sums["base"]
        for name, (own, bare) in sums.items():
            out[name]["ratio_over_base"] = round((own / bare) / (base_own / base_bare), 3)
    return out


def control_share(run_dir: Path) -> float:
    """A run's control CPU over its SUMO stepping CPU (``control_cpu_s / sumo_cpu_s`` of its summary)."""
    summary = json.loads((run_dir / "summary.json").read_text())
    control, sumo = summary.get("control_cpu_s"), summary.get("sumo_cpu_s")
    if control is None or not sumo:  # through TraCI SUMO's CPU is not known; a base run may round to 0
        return 0.0 if control == 0 else math.nan
    return float(control) / float(sumo)


def cpu_s() -> float:
    """CPU time (s, user + system) of this process and its finished children (the batch's workers)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def grid(args: argparse.Namespace) -> BatchSpec:
    """The benchmarked grid: a spec file (its first ``--seeds``) or the small built-in one."""
    if args.spec is None:
        spec = BatchSpec(scenarios=("1A", "2C"), controllers=("base", "comc-oracle"), seeds=(1, 2, 3, 4))
    else:
        spec = load_spec(Path(args.spec))
    if args.seeds is not None:
        spec = dataclasses.replace(spec, seeds=spec.seeds[: args.seeds])
    if args.controllers is not None:
        spec = dataclasses.replace(spec, controllers=tuple(args.controllers.split(",")))
    if args.duration is not None:
        spec = dataclasses.replace(spec, duration_s=args.duration)
    elif args.spec is None:
        spec = dataclasses.replace(spec, duration_s=900.0)
    return spec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", help="batch spec TOML (default: 1A and 2C, base and comc, 4 seeds)")
    parser.add_argument("--seeds", type=int, help="keep the spec's first K seeds")
    parser.add_argument("--controllers", help="comma-separated subset of the spec's controllers")
    parser.add_argument("--duration", type=float, help="horizon (s) of every run")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--jobs1", action="store_true", help="also time the batch with --jobs 1")
    design = parser.add_mutually_exclusive_group()  # two designs of the same measurement
    design.add_argument("--twice", action="store_true", help="run the batch again after its replays")
    design.add_argument("--paired", action="store_true", help="replay each run beside a run of it again")
    args = parser.parse_args()
    spec = grid(args)
    runs = len(spec.tasks())
    with tempfile.TemporaryDirectory(prefix="comc-bench-batch-") as tmp:
        walls = {}
        if args.jobs1:
            walls[1], _ = timed_batch(spec, Path(tmp) / "jobs1", 1)
        first_s, batch_cpu_s = timed_batch(spec, Path(tmp) / "batch", args.jobs)
        if args.paired:
            runs_own_s = own_s([run_folder(Path(tmp) / "batch", task) for task in spec.tasks()])
            overhead = args.jobs * first_s / runs_own_s
            start = time.perf_counter()
            paired_dirs, paired_runs_s, paired_replays_s = paired(
                spec, Path(tmp) / "batch", Path(tmp), args.jobs
            )
            paired_wall_s = time.perf_counter() - start
            rerun_over_replay = sum(paired_runs_s) / sum(paired_replays_s)
            report = {
                "runs": runs,
                "jobs": args.jobs,
                f"wall_s_jobs{args.jobs}": round(first_s, 2),
                "batch_cpu_s": round(batch_cpu_s, 2),
                "runs_own_sum_s": round(runs_own_s, 2),
                "batch_overhead": round(overhead, 3),
                "paired_phase_wall_s": round(paired_wall_s, 2),
                "paired_runs_own_sum_s": round(sum(paired_runs_s), 2),
                "paired_replays_sum_s": round(sum(paired_replays_s), 2),
                "physical_limit_s": round(sum(paired_replays_s) / args.jobs, 2),
                "paired_runs_over_replays": round(rerun_over_replay, 3),
                "ratio_to_limit_paired": round(overhead * rerun_over_replay, 3),
                "ratio_to_limit_plain": round(first_s / (sum(paired_replays_s) / args.jobs), 3),
                "target_ratio": TARGET_RATIO,
                "target_control_share": TARGET_CONTROL_SHARE,
                "by_controller_paired": by_controller([paired_dirs], paired_replays_s),
                "cores": os.cpu_count(),
            }
            if args.jobs1:
                report["wall_s_jobs1"] = round(walls[1], 2)
                report["speedup"] = round(walls[1] / first_s, 2)
            print(json.dumps(report, indent=2))
            return
        run_dirs = sorted((Path(tmp) / "batch" / RUNS_DIR).iterdir())
        start = time.perf_counter()
        with ThreadPoolExecutor(args.jobs) as pool:  # the replays as a batch of their own, same jobs
            scratch = [Path(tmp) / f"replay-{i}" for i in range(len(run_dirs))]
            replays = list(pool.map(replay, run_dirs, scratch))
        replays_wall_s = time.perf_counter() - start
        batch_walls_s, batches = [first_s], [run_dirs]
        if args.twice:
            again_s, again_cpu_s = timed_batch(spec, Path(tmp) / "again", args.jobs)
            batch_walls_s.append(again_s)
            batch_cpu_s = (batch_cpu_s + again_cpu_s) / 2
            batches.append(sorted((Path(tmp) / "again" / RUNS_DIR).iterdir()))
        replays_s = [wall for wall, _ in replays]
        controllers = by_controller(batches, replays_s)
    wall_s = sum(batch_walls_s) / len(batch_walls_s)
    limit_s = sum(replays_s) / args.jobs
    report = {
        "runs": runs,
        "scenarios": list(spec.scenarios),
        "controllers": list(spec.controllers),
        "seeds": list(spec.seeds),
        "duration_s": spec.duration_s,
        "jobs": args.jobs,
        f"wall_s_jobs{args.jobs}": round(wall_s, 2),
        "sumo_replays_sum_s": round(sum(replays_s), 2),
        "physical_limit_s": round(limit_s, 2),
        "ratio_to_limit": round(wall_s / limit_s, 3),
        f"sumo_replays_wall_s_jobs{args.jobs}": round(replays_wall_s, 2),
        "ratio_to_replays_wall": round(wall_s / replays_wall_s, 3),
        "batch_cpu_s": round(batch_cpu_s, 2),
        "sumo_replays_cpu_s": round(sum(cpu for _, cpu in replays), 2),
        "cpu_ratio": round(batch_cpu_s / sum(cpu for _, cpu in replays), 3),
        "target_ratio": TARGET_RATIO,
        "runs_per_min": round(60 * runs / wall_s, 2),
        "by_controller": controllers,
        "cores": os.cpu_count(),
    }
    if args.twice:
        report["batch_before_after_replays_s"] = [round(w, 2) for w in batch_walls_s]
        report["ratio_to_limit_before_after"] = [round(w / limit_s, 3) for w in batch_walls_s]
    if args.jobs1:
        report["wall_s_jobs1"] = round(walls[1], 2)
        report["speedup"] = round(walls[1] / wall_s, 2)
    print(json.dumps(report, indent=2))


def timed_batch(spec: BatchSpec, out: Path, jobs: int) -> tuple[float, float]:
    """Run the batch into ``out``; its wall and CPU time (s, this process and its workers)."""
    start, cpu_start_s = time.perf_counter(), cpu_s()
    result = run_batch(spec, out, jobs=jobs, progress=False)
    wall_s, used_cpu_s = time.perf_counter() - start, cpu_s() - cpu_start_s
    assert result.ok, result.failed
    return wall_s, used_cpu_s


if __name__ == "__main__":
    main()
