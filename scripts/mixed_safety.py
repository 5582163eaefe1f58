"""Who collided with whom in a penetration sweep's CoMC runs: controlled vehicles, CAVs, humans.

For every CoMC run of a batch folder, each collision of ``collisions.csv`` is classed by its two
vehicles: *controlled* (F of a cycle, or a platoon member CoMC steered: a CAV before the platoon's
first human-driven member, ``cycles.parquet``), CAV or human-driven (``routes.rou.xml`` vTypes).
Prints one row per scenario (share) and writes ``mixed_safety.csv`` into the batch folder:

    .venv/bin/python scripts/mixed_safety.py runs/final-mixed
"""

from __future__ import annotations

import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd

from comc_sim.controllers.names import PAPER_COMC

HDV_TYPES = {"main_hdv", "ramp_hdv"}
"""The vTypes of human-driven vehicles (comc_sim.corridor.demand)."""


def controlled_vehicles(cycles: pd.DataFrame) -> set[str]:
    """F of every cycle and the members steered by CoMC (those before the self-driving part)."""
    out: set[str] = set(cycles["facilitator"].dropna())
    for members, self_driving in zip(cycles["members"], cycles["self_driving_members"], strict=True):
        names = [m for m in str(members or "").split(",") if m]
        out.update(names[: len(names) - int(self_driving or 0)])
    return out


def classify(run: Path) -> dict[str, object]:
    """Collision counts of one CoMC run by the kind of vehicles involved."""
    summary = json.loads((run / "summary.json").read_text())
    humans = {
        v.get("id", "")
        for v in ET.parse(run / "routes.rou.xml").getroot().iter("vehicle")
        if v.get("type") in HDV_TYPES
    }
    controlled = controlled_vehicles(pd.read_parquet(run / "cycles.parquet"))
    collisions = pd.read_csv(run / "collisions.csv")
    pairs = list(zip(collisions["collider"], collisions["victim"], strict=True))
    return {
        "scenario": summary["scenario"],
        "seed": summary["seed"],
        "collisions": len(pairs),
        "both_controlled": sum(a in controlled and b in controlled for a, b in pairs),
        "both_cav": sum(a not in humans and b not in humans for a, b in pairs),
        "any_controlled": sum(a in controlled or b in controlled for a, b in pairs),
        "teleports": summary["teleports"],
    }


def main(batch_dir: Path) -> None:
    """Class the collisions of every CoMC run in ``batch_dir/runs``; print and write the totals."""
    runs = sorted((batch_dir / "runs").glob(f"*-{PAPER_COMC}-s*"))
    rows = [classify(run) for run in runs if (run / "summary.json").is_file()]  # complete runs only
    table = pd.DataFrame(rows).groupby("scenario").sum(numeric_only=True).drop(columns="seed")
    table.insert(0, "runs", pd.DataFrame(rows).groupby("scenario").size())
    table.to_csv(batch_dir / "mixed_safety.csv")
    print(table.to_string())


if __name__ == "__main__":
    main(Path(sys.argv[1]))
