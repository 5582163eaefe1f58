"""Regenerate the regression reference in ``results/reference`` (run on purpose, never by a test).

It reruns the small fixed-seed batch of ``experiments/reference.toml`` (1A and 2C, base and
CoMC, seed 7, 900 s) and writes ``delays.csv`` (one row per run: travel times, delays, throughput,
counts) and ``reference.json`` (SUMO version, spec, how it was made). ``tests/test_regression.py``
reruns the same batch and compares. Run it after a change that is meant to move the numbers, look
at the diff of ``delays.csv``, and commit it with the change that explains it:

    .venv/bin/python scripts/update_reference.py
"""

from __future__ import annotations

import json
import platform
import sys
import tempfile
from datetime import UTC, datetime
from pathlib import Path

from comc_sim.experiments.reference import REFERENCE_SPEC, reference_table, run_reference_batch
from comc_sim.sim.runner import sumo_version

REFERENCE_DIR = Path(__file__).resolve().parents[1] / "results" / "reference"
"""The committed regression reference of this repository."""


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="comc-reference-") as tmp:
        table = reference_table(run_reference_batch(Path(tmp)))
    REFERENCE_DIR.mkdir(parents=True, exist_ok=True)
    table.to_csv(REFERENCE_DIR / "delays.csv", index=False, float_format="%.6f")
    meta = {
        "sumo_version": sumo_version(),
        "spec": str(REFERENCE_SPEC.name),
        "spec_text": REFERENCE_SPEC.read_text(),
        "made_by": "scripts/update_reference.py",
        "made_at": datetime.now(UTC).isoformat(timespec="seconds"),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
    }
    (REFERENCE_DIR / "reference.json").write_text(json.dumps(meta, indent=2) + "\n")
    print(table.to_string(index=False))
    print(f"wrote {REFERENCE_DIR / 'delays.csv'} and reference.json (SUMO {meta['sumo_version']})")


if __name__ == "__main__":
    main()
