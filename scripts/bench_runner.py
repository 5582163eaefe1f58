"""Benchmark: wall time of ``comc run`` (libsumo + all recorders + tables) against plain ``sumo``.

Both replay the same ``sumo.sumocfg`` (same demand, seed and SUMO outputs); the ratio is the cost of
the Python runner, its controller hook and the derived tables. Targets: the base case at
most 1.15 on 7200 s and 1.3 on shorter runs, CoMC (``--controller comc-oracle``; the replay is the same
uncontrolled demand) 1.3 on 7200 s; peak memory at most twice the bare ``sumo``'s. For reference it
also times libsumo advancing the same configuration in one ``simulationStep`` call (no Python loop,
no tables): the part of the ratio that is libsumo itself; and the same after importing pandas and
pyarrow (``libsumo_and_tables_ratio``): the floor of any runner that reads its tables with them.

    .venv/bin/python scripts/bench_runner.py [SCENARIO] [--seed N] [--duration S] [--repeat K]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from comc_sim.corridor.network import sumo_tool

LIBSUMO_ONLY = (
    "import libsumo; libsumo.start(['sumo', '-c', '{cfg}']); libsumo.simulationStep({end}); libsumo.close()"
)
"""libsumo alone on the same configuration, one call to the horizon."""

LIBSUMO_AND_TABLES = "import pandas, pyarrow.parquet; " + LIBSUMO_ONLY
"""The same with the table libraries every run reads its outputs with imported: the lowest wall time a
Python runner on libsumo and pandas can reach (libsumo holds the GIL while it steps, so an import
cannot hide behind the simulation)."""

LONG_RUN_S = 7200.0
"""Horizon (s) from which a run counts as long (its fixed costs matter less)."""
TARGETS = {
    ("base", True): 1.15,
    ("base", False): 1.3,
    ("comc-oracle", True): 1.3,
    ("comc-oracle", False): 1.5,
}
"""Target ratio by controller and whether the run is long (CoMC: the fixed plan)."""


WARM_UP = "import comc_sim.cli, comc_sim.sim.runner, comc_sim.controllers.comc, comc_sim.sim.metrics, libsumo"
"""Imported once, untimed, so that the timed runs read their modules' cached bytecode."""


def python_env(cache: Path) -> dict[str, str]:
    """The Python children's environment: bytecode cached in ``cache`` (:data:`WARM_UP` fills it).

    A user's install caches the bytecode of what it imports after its first run. A machine that
    sets PYTHONDONTWRITEBYTECODE (this testbed's development machine does) would have every timed
    run compile its imports from source instead, about 2.5 s a run that are Python's, not the
    runner's; the bare ``sumo`` replay has no such cost.
    """
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(cache)
    return env


def timed(
    cmd: list[str], cwd: Path | None = None, env: dict[str, str] | None = None
) -> tuple[float, float, float]:
    """Wall time (s), CPU time (s, user + system) and peak resident memory (MiB) of a subprocess.

    The subprocess must succeed. CPU time is what a loaded machine disturbs least. Its children
    (the ``sumo`` binary of a base run) count in the CPU time, and in the peak as the largest of the
    processes. Linux counts in a child's peak the memory of the process it was forked from: this
    script's own (``bench_peak_mib``) must stay below every peak it measures, so it imports no SUMO
    or table library (until 2026-12, importing ``comc_sim.sim.runner`` made it 183 MiB, and every replay of
    a 1800 s run measured 183 MiB instead of its 78).
    """
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall_s = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, cmd)
    return wall_s, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0  # Linux reports KiB


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="2C")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--duration", type=float, default=7200.0)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument(
        "--controller",
        default="base",
        choices=("base", "comc-oracle"),
        help="controller of the timed run (targets: TARGETS)",
    )
    args = parser.parse_args()
    comc = str(Path(sys.executable).parent / "comc")
    runner_s: list[float] = []
    sumo_s: list[float] = []
    floor_s: list[float] = []
    tables_s: list[float] = []
    runner_mib: list[float] = []
    sumo_mib: list[float] = []
    runner_cpu: list[float] = []
    sumo_cpu: list[float] = []
    with tempfile.TemporaryDirectory(prefix="comc-bench-") as tmp:
        env = python_env(Path(tmp) / "pycache")
        warm_up_s = timed([sys.executable, "-c", WARM_UP], env=env)[0]
        for i in range(args.repeat):
            run_dir = Path(tmp) / f"run{i}"
            wall_s, cpu_s, mib = timed(
                [
                    comc,
                    "run",
                    args.scenario,
                    "--controller",
                    args.controller,
                    "--seed",
                    str(args.seed),
                    "--duration",
                    str(args.duration),
                    "--out",
                    str(run_dir),
                    "--no-progress",
                ],
                env=env,
            )
            runner_s.append(wall_s)
            runner_cpu.append(cpu_s)
            runner_mib.append(mib)
            replay = Path(tmp) / f"replay{i}"
            shutil.copytree(run_dir, replay)
            wall_s, cpu_s, mib = timed([sumo_tool("sumo"), "-c", "sumo.sumocfg"], cwd=replay)
            sumo_s.append(wall_s)
            sumo_cpu.append(cpu_s)
            sumo_mib.append(mib)
            floor = Path(tmp) / f"floor{i}"
            shutil.copytree(run_dir, floor)
            for code, times in ((LIBSUMO_ONLY, floor_s), (LIBSUMO_AND_TABLES, tables_s)):
                script = code.format(cfg=floor / "sumo.sumocfg", end=args.duration)
                times.append(timed([sys.executable, "-c", script], env=env)[0])
        summary = json.loads((Path(tmp) / "run0" / "summary.json").read_text())
    target = TARGETS[(args.controller, args.duration >= LONG_RUN_S)]
    runner, bare, floor_wall = (
        statistics.median(runner_s),
        statistics.median(sumo_s),
        statistics.median(floor_s),
    )
    print(
        json.dumps(
            {
                "scenario": args.scenario,
                "controller": args.controller,
                "seed": args.seed,
                "duration_s": args.duration,
                "repeat": args.repeat,
                "comc_run_wall_s": round(runner, 3),
                "sumo_replay_wall_s": round(bare, 3),
                "ratio": round(runner / bare, 3),
                "comc_run_cpu_s": round(statistics.median(runner_cpu), 3),
                "sumo_replay_cpu_s": round(statistics.median(sumo_cpu), 3),
                "cpu_ratio": round(statistics.median(runner_cpu) / statistics.median(sumo_cpu), 3),
                "libsumo_only_wall_s": round(floor_wall, 3),
                "libsumo_only_ratio": round(floor_wall / bare, 3),
                "libsumo_and_tables_ratio": round(statistics.median(tables_s) / bare, 3),
                "target": target,
                "comc_run_peak_mib": round(max(runner_mib)),
                "sumo_replay_peak_mib": round(max(sumo_mib)),
                "memory_ratio": round(max(runner_mib) / max(sumo_mib), 2),
                "memory_target": 2.0,
                "bench_peak_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0),
                "warm_up_import_s": round(warm_up_s, 3),
                "runner_inner_wall_s": summary["wall_s"],
                "vehicles_completed": summary["vehicles_completed"],
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
