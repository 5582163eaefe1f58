"""Who collided with whom in a penetration sweep's CoMC runs, and what each had last been told.

For every CoMC run of a batch folder, each colliding pair of ``collision_control.csv`` (the run's
record of both vehicles' command states at the first step of contact, comc_sim.sim.command_log) is
classed: *near control* when either vehicle was under a command or had been handed back within
10 s; *under control* when either was under a command; CAV or human-driven (``routes.rou.xml``
vTypes). Prints one row per scenario (share) and writes ``mixed_safety.csv`` (the totals) and
``mixed_collisions.csv`` (every pair with both states and last commands) into the batch folder:

    .venv/bin/python scripts/mixed_safety.py runs/final-mixed
"""

from __future__ import annotations

import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd

from comc_sim.controllers.names import PAPER_COMC
from comc_sim.sim.command_log import COLLISION_CONTROL, UNDER_CONTROL

HDV_TYPES = {"main_hdv", "ramp_hdv"}
"""The vTypes of human-driven vehicles (comc_sim.corridor.demand)."""


def collisions(run: Path) -> pd.DataFrame:
    """One CoMC run's colliding pairs with both vehicles' command states and kinds (CAV or human)."""
    summary = json.loads((run / "summary.json").read_text())
    humans = {
        v.get("id", "")
        for v in ET.parse(run / "routes.rou.xml").getroot().iter("vehicle")
        if v.get("type") in HDV_TYPES
    }
    pairs = pd.read_csv(run / COLLISION_CONTROL)
    return pairs.assign(
        scenario=summary["scenario"],
        seed=summary["seed"],
        run=run.name,
        both_cav=~pairs["collider"].isin(humans) & ~pairs["victim"].isin(humans),
        under_control=pairs["collider_state"].str.startswith(UNDER_CONTROL)
        | pairs["victim_state"].str.startswith(UNDER_CONTROL),
    )


def classify(run: Path, pairs: pd.DataFrame) -> dict[str, object]:
    """Collision counts of one CoMC run by the vehicles involved and their command states (its ``pairs``)."""
    summary = json.loads((run / "summary.json").read_text())
    return {  # SUMO's own count: a run that CoMC left to SUMO alone keeps no command states
        "scenario": summary["scenario"],
        "seed": summary["seed"],
        "collisions": summary["collisions"],
        "near_control": int(pairs["near_control"].sum()),
        "under_control": int(pairs["under_control"].sum()),
        "both_cav": int(pairs["both_cav"].sum()),
        "teleports": summary["teleports"],
    }


def main(batch_dir: Path) -> None:
    """Class the collisions of every CoMC run in ``batch_dir/runs``; print and write the totals."""
    found = sorted((batch_dir / "runs").glob(f"*-{PAPER_COMC}-s*"))
    runs = [run for run in found if (run / "summary.json").is_file()]  # complete runs only
    pairs = [collisions(run) for run in runs]
    rows = pd.DataFrame([classify(run, p) for run, p in zip(runs, pairs, strict=True)])
    table = rows.groupby("scenario").sum(numeric_only=True).drop(columns="seed")
    table.insert(0, "runs", rows.groupby("scenario").size())
    table.to_csv(batch_dir / "mixed_safety.csv")
    pd.concat(pairs, ignore_index=True).to_csv(batch_dir / "mixed_collisions.csv", index=False)
    print(table.to_string())


if __name__ == "__main__":
    main(Path(sys.argv[1]))
