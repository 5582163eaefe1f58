"""What the lanes of a multi-lane run did: the lane split, the lane changes by stream, place and reason.

Reads a run folder's ``summary.json`` and ``lane_changes.parquet`` (written on a freeway of more
than one lane) and prints a short Markdown report:

    .venv/bin/python scripts/lane_report.py runs/2L-2C-base-s1
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from comc_sim.config import ConfigError
from comc_sim.sim.lanes import MERGE_LANE, moved_left_before_merge
from comc_sim.sim.run_files import read_summary, read_table


def _changes_table(changes: pd.DataFrame) -> str:
    """Lane changes by stream, from and to lane, upstream of MP or not, and SUMO's reason."""
    where = changes["x_m"].lt(0).map({True: "before MP", False: "from MP on"})
    counts = (
        changes.assign(where=where)
        .groupby(["stream", "from_lane", "to_lane", "where", "reason"])
        .size()
        .rename("changes")
        .reset_index()
    )
    lines = ["| stream | from lane | to lane | where | reason | changes |", "|---|---|---|---|---|---|"]
    lines.extend(
        f"| {r.stream} | {r.from_lane} | {r.to_lane} | {r.where} | {str(r.reason).replace('|', ' + ')} "
        f"| {r.changes} |"
        for r in counts.itertuples()
    )
    return "\n".join(lines)


def report(run_dir: Path) -> str:
    """The run's lane report (Markdown)."""
    summary = read_summary(run_dir / "summary.json")
    lanes = int(summary.get("main_lanes", 1))
    if lanes < 2:
        raise ConfigError(f"{run_dir}: a one-lane run (main_lanes = {lanes}); nothing to report per lane")
    changes = read_table(run_dir / "lane_changes.parquet")
    main = changes[changes["stream"] == "main"]
    right = main[main["to_lane"] < main["from_lane"]]
    moved = moved_left_before_merge(changes)
    flows = {
        place: [summary.get(f"lane{k}_flow_{place}_vph", float("nan")) for k in range(lanes)]
        for place in ("entry", "merge")
    }
    out = [
        f"# Lanes of {run_dir.name} ({summary['scenario']}, {summary.get('controller', '')}, seed "
        f"{summary['seed']}, {summary['duration_s']:g} s)",
        "",
        "| place | " + " | ".join(f"lane {k} veh/h" for k in range(lanes)) + " | merge lane's share |",
        "|---|" + "---|" * (lanes + 1),
    ]
    for place, values in flows.items():
        share = summary.get(f"merge_lane_share_{place}", float("nan"))
        out.append(f"| {place} | " + " | ".join(f"{v:.0f}" for v in values) + f" | {share:.1%} |")
    out += [
        "",
        f"- lane changes: {len(changes)} ({summary['lane_changes_per_vehicle']:.2f} per vehicle demanded)",
        f"- mainline vehicles moving left out of the merge lane (lane {MERGE_LANE}) before MP: "
        f"{len(moved)} ({summary['main_moved_left_share']:.1%} of the mainline demand)",
        f"- mainline changes to the right: {len(right)} by {right['veh'].nunique()} vehicles, "
        f"{int((right['x_m'] < 0).sum())} of them before MP",
        "",
        _changes_table(changes),
    ]
    return "\n".join(out) + "\n"


def main(argv: list[str]) -> int:
    """Print the report of the run folder named on the command line."""
    if len(argv) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        print(report(Path(argv[0])), end="")
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
