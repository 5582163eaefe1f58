"""Benchmark: wall time of ``comc run`` (libsumo + all recorders + tables) against plain ``sumo``.

Both replay the same ``sumo.sumocfg`` (same demand, seed and SUMO outputs); the ratio is the cost of
the Python runner, its controller hook and the derived tables. Target: at most 1.3 for the base case,
1.5 for CoMC (``--controller comc``; the replay is the same uncontrolled demand). For reference it
also times libsumo advancing the same configuration in one ``simulationStep`` call (no Python loop,
no tables): the part of the ratio that is libsumo itself.

    .venv/bin/python scripts/bench_runner.py [SCENARIO] [--seed N] [--duration S] [--repeat K]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from comc_sim.sim import sumo_binary

LIBSUMO_ONLY = (
    "import libsumo; libsumo.start(['sumo', '-c', '{cfg}']); libsumo.simulationStep({end}); libsumo.close()"
)
"""libsumo alone on the same configuration, one call to the horizon."""


def timed(cmd: list[str], cwd: Path | None = None) -> float:
    """Wall time (s) of a subprocess that must succeed."""
    start = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="2C")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--duration", type=float, default=7200.0)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument(
        "--controller",
        default="base",
        choices=("base", "comc"),
        help="controller of the timed run (target 1.3x for base, 1.5x for comc)",
    )
    args = parser.parse_args()
    comc = str(Path(sys.executable).parent / "comc")
    runner_s, sumo_s, floor_s = [], [], []
    with tempfile.TemporaryDirectory(prefix="comc-bench-") as tmp:
        for i in range(args.repeat):
            run_dir = Path(tmp) / f"run{i}"
            runner_s.append(
                timed(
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
                    ]
                )
            )
            replay = Path(tmp) / f"replay{i}"
            shutil.copytree(run_dir, replay)
            sumo_s.append(timed([sumo_binary(), "-c", "sumo.sumocfg"], cwd=replay))
            floor = Path(tmp) / f"floor{i}"
            shutil.copytree(run_dir, floor)
            floor_s.append(
                timed(
                    [sys.executable, "-c", LIBSUMO_ONLY.format(cfg=floor / "sumo.sumocfg", end=args.duration)]
                )
            )
        summary = json.loads((Path(tmp) / "run0" / "summary.json").read_text())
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
                "libsumo_only_wall_s": round(floor_wall, 3),
                "libsumo_only_ratio": round(floor_wall / bare, 3),
                "target": 1.3 if args.controller == "base" else 1.5,
                "runner_inner_wall_s": summary["wall_s"],
                "vehicles_completed": summary["vehicles_completed"],
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
