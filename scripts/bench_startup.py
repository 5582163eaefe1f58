"""Benchmark: start-up time of ``comc --help`` and ``comc plan`` against a bare Python interpreter.

Each command runs ``--repeat`` times as a fresh process (the way a shell and every batch worker
starts it); the median wall time is printed with the modules the CLI imports before any command
runs. Target: both under 0.3 s; the entry point imports no numpy, pandas, matplotlib or
dask until a command uses them.

    .venv/bin/python scripts/bench_startup.py [--repeat K]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

TARGET_S = 0.3
"""Start-up target (s) of ``comc --help`` and ``comc plan``."""

HEAVY_MODULES = ("numpy", "pandas", "matplotlib", "dask", "pyarrow", "scipy", "libsumo", "optuna")
"""Modules the CLI entry point should not import before a command needs them."""

IMPORTED_BY_ENTRY = (
    "import sys; import comc_sim.cli; "
    "print(','.join(m for m in {mods!r} if m in sys.modules))"
)
"""Which of :data:`HEAVY_MODULES` importing the CLI entry point loads."""


def median_wall_s(cmd: list[str], repeat: int) -> float:
    """Median wall time (s) of ``cmd`` over ``repeat`` fresh processes (each must succeed)."""
    walls = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        walls.append(time.perf_counter() - start)
    return statistics.median(walls)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    comc = str(Path(sys.executable).parent / "comc")
    commands = {
        "python_bare": [sys.executable, "-c", "pass"],
        "comc_help": [comc, "--help"],
        "comc_plan": [comc, "plan", "--main", "1800", "--ramp", "500"],
        "comc_plan_json": [comc, "plan", "--main", "1800", "--ramp", "500", "--json"],
        "comc_run_help": [comc, "run", "--help"],
    }
    walls = {name: median_wall_s(cmd, args.repeat) for name, cmd in commands.items()}
    heavy = subprocess.run(
        [sys.executable, "-c", IMPORTED_BY_ENTRY.format(mods=HEAVY_MODULES)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    print(
        json.dumps(
            {
                "repeat": args.repeat,
                **{f"{name}_s": round(wall, 3) for name, wall in walls.items()},
                "target_s": TARGET_S,
                "entry_point_imports": heavy.split(",") if heavy else [],
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
