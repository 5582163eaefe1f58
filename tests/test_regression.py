"""Regression tier: rerun the reference batch and compare with results/reference (same SUMO only)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from comc_sim.experiments.reference import compare, reference_table, run_reference_batch
from comc_sim.sim.runner import sumo_version

REFERENCE_DIR = Path(__file__).resolve().parents[1] / "results" / "reference"
"""The committed regression reference of this repository."""

pytestmark = pytest.mark.regression


def test_reference_batch_reproduces_the_pinned_delay_table(tmp_path: Path) -> None:
    meta = json.loads((REFERENCE_DIR / "reference.json").read_text())
    if meta["sumo_version"] != sumo_version():
        pytest.fail(
            f"results/reference was made with SUMO {meta['sumo_version']}, this is SUMO {sumo_version()}: "
            "numbers are not comparable across versions; regenerate with scripts/update_reference.py "
            "and review the diff"
        )
    expected = pd.read_csv(REFERENCE_DIR / "delays.csv")
    actual = reference_table(run_reference_batch(tmp_path))
    moved = compare(expected, actual)
    assert not moved, "numbers moved against results/reference:\n" + "\n".join(moved)


def test_compare_names_the_number_that_moved() -> None:
    expected = pd.read_csv(REFERENCE_DIR / "delays.csv")
    actual = expected.copy()
    actual.loc[0, "ramp_delay_s"] += 0.5
    actual.loc[1, "collisions"] += 1
    moved = compare(expected, actual)
    assert len(moved) == 2
    first = expected.iloc[0]
    assert moved[0].startswith(f"{first['scenario']}-{first['controller']}-s{first['seed']} ramp_delay_s:")
    assert "+0.5000" in moved[0] and "collisions" in moved[1]
    assert compare(expected, expected) == []
