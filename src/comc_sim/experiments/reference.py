"""The regression reference: a small fixed-seed batch whose delay table is pinned in results/.

``scripts/update_reference.py`` writes it on purpose into the repository's ``results/reference``;
``tests/test_regression.py`` reruns the batch and compares with :data:`TOLERANCES`. Where the
reference lives is the caller's: this module only runs, tabulates and compares. SUMO is
deterministic for a given version, seed and platform (same seed, byte-identical outputs across the
CLI, libsumo and processes), so the numbers agree up to floating-point summation order; the
tolerances only absorb that, and any change to the model, the controller or the measurement moves
them by far more.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from comc_sim.experiments.batch import run_batch
from comc_sim.experiments.report import load_runs
from comc_sim.experiments.spec import builtin_experiment_dir, load_spec
from comc_sim.sim.metrics import HEADLINE_METRICS, SAFETY_METRICS

REFERENCE_SPEC = builtin_experiment_dir() / "reference.toml"
"""The batch the reference is made from."""

COLUMNS = [*HEADLINE_METRICS, *SAFETY_METRICS]
"""The pinned figures of each run."""

TOLERANCES = {
    "_s": 0.01,  # seconds: the precision the tables are printed with
    "throughput_vph": 0.1,  # veh/h: one vehicle in 2 h moves it by 0.5 (after the warm-up cut)
}
"""Absolute tolerance per column (by name or suffix); counts must match exactly."""


def tolerance(column: str) -> float:
    """The absolute tolerance of one column (0 for counts)."""
    if column in TOLERANCES:
        return TOLERANCES[column]
    return TOLERANCES["_s"] if column.endswith("_s") else 0.0


def run_reference_batch(batch_dir: Path, jobs: int = 2) -> Path:
    """Run the reference batch into ``batch_dir`` (it must succeed); return the folder."""
    result = run_batch(load_spec(REFERENCE_SPEC), batch_dir, jobs=jobs, progress=False)
    if not result.ok:
        raise RuntimeError(f"reference batch failed: {result.failed}")
    return batch_dir


def reference_table(batch_dir: Path) -> pd.DataFrame:
    """The pinned table of a batch: one row per run, sorted."""
    runs = load_runs(batch_dir)
    table = runs[["scenario", "controller", "seed", *COLUMNS]].sort_values(["scenario", "controller", "seed"])
    return table.reset_index(drop=True)


def compare(expected: pd.DataFrame, actual: pd.DataFrame) -> list[str]:
    """Every number that moved beyond its tolerance, as 'run column: expected -> actual (diff)'."""
    moved = []
    key = ["scenario", "controller", "seed"]
    merged = expected.merge(actual, on=key, how="outer", suffixes=("_ref", "_now"), indicator=True)
    for _, row in merged.iterrows():
        name = f"{row['scenario']}-{row['controller']}-s{row['seed']}"
        if row["_merge"] != "both":
            moved.append(f"{name}: only in {'the reference' if row['_merge'] == 'left_only' else 'this run'}")
            continue
        for col in COLUMNS:
            ref, now = float(row[f"{col}_ref"]), float(row[f"{col}_now"])
            if abs(now - ref) > tolerance(col) + 1e-12:
                moved.append(
                    f"{name} {col}: {ref:.4f} -> {now:.4f} ({now - ref:+.4f}, tolerance {tolerance(col)})"
                )
    return moved
