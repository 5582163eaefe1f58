"""Benchmark the planner: median wall time of one breakpoint solve and one brute-force solve.

Target: one plan in under 1 ms, so plans can be recomputed online every few seconds.
Run: .venv/bin/python scripts/bench_planner.py [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

from comc_sim.planner.bruteforce import solve_bruteforce
from comc_sim.planner.inputs import SECONDS_PER_HOUR, load_paper
from comc_sim.planner.model import Model, solve


def median_s(func: Callable[[], object], repeat: int) -> float:
    """Median wall time of ``func`` over ``repeat`` calls, after one warm-up call."""
    func()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=200, help="breakpoint solves per scenario")
    args = parser.parse_args()
    spec = load_paper()
    print(f"{'scenario':8} {'breakpoint (ms)':>16} {'brute force (ms)':>17} {'ratio':>7}")
    fast_all = []
    for row in spec.table4:
        model = Model(
            spec.params, row.demand.main_vph / SECONDS_PER_HOUR, row.demand.ramp_vph / SECONDS_PER_HOUR
        )
        fast = median_s(lambda m=model: solve(m), args.repeat)
        brute = median_s(lambda m=model: solve_bruteforce(m), max(3, args.repeat // 50))
        fast_all.append(fast)
        print(f"{row.name:8} {fast * 1e3:16.3f} {brute * 1e3:17.1f} {brute / fast:7.0f}")
    overall = statistics.median(fast_all) * 1e3
    print(
        f"median breakpoint solve over Table IV: {overall:.3f} ms "
        f"(target < 1 ms: {'met' if overall < 1 else 'NOT met'})"
    )


if __name__ == "__main__":
    main()
