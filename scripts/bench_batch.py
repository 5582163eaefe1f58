"""Benchmark batch throughput: the same small grid with ``--jobs 1`` and with ``--jobs N``.

Target (issue 5): near-linear in the cores. Prints wall times, runs per minute and the speed-up.

    .venv/bin/python scripts/bench_batch.py [--jobs N] [--seeds K] [--duration S]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from comc_sim.batch import BatchSpec, run_batch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--duration", type=float, default=900.0)
    args = parser.parse_args()
    spec = BatchSpec(
        scenarios=("1A", "2C"),
        controllers=("base", "comc"),
        seeds=tuple(range(1, args.seeds + 1)),
        duration_s=args.duration,
    )
    runs = len(spec.tasks())
    walls = {}
    with tempfile.TemporaryDirectory(prefix="comc-bench-batch-") as tmp:
        for jobs in sorted({1, args.jobs}):
            start = time.perf_counter()
            result = run_batch(spec, Path(tmp) / f"jobs{jobs}", jobs=jobs, progress=False)
            walls[jobs] = time.perf_counter() - start
            assert result.ok, result.failed
    report = {
        "runs": runs,
        "duration_s": args.duration,
        **{f"wall_s_jobs{j}": round(w, 2) for j, w in walls.items()},
        **{f"runs_per_min_jobs{j}": round(60 * runs / w, 2) for j, w in walls.items()},
        "speedup": round(walls[1] / walls[args.jobs], 2),
        "cores": os.cpu_count(),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
