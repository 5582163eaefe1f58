"""Lane-level measurements of a run on a multi-lane freeway: lane changes and the flow on each lane.

Lanes are mainline lanes, counted from the right: 0 is the merge lane the acceleration lane joins,
-1 the acceleration lane itself (:meth:`CorridorGeometry.main_lane_of`). Positions are x_m, signed
from MP. A one-lane run has none of these (SUMO is not asked for its lane changes there).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from comc_sim.planner.inputs import SECONDS_PER_HOUR
from comc_sim.sim.records import RunRecords

MERGE_LANE = 0
"""The mainline lane the acceleration lane joins."""

SECTION_M = 100.0
"""Length of the sections lane changes are counted in (the cross-sections' spacing)."""


def moved_left_before_merge(changes: pd.DataFrame) -> pd.Series:
    """Mainline vehicles' changes out of the merge lane upstream of MP (a change of each, at most)."""
    left = changes[
        (changes["stream"] == "main") & (changes["from_lane"] == MERGE_LANE)
        & (changes["to_lane"] == MERGE_LANE + 1) & (changes["x_m"] < 0)
    ]  # fmt: skip
    return left.drop_duplicates("veh")["veh"]


def lane_change_sections(changes: pd.DataFrame, section_m: float = SECTION_M) -> pd.DataFrame:
    """Lane changes per section of ``section_m`` (its upstream end ``from_m``), stream and direction.

    ``direction`` is "left" or "right"; a ramp vehicle leaving the acceleration lane is a change left.
    """
    columns = ["from_m", "stream", "direction", "changes"]
    if changes.empty:
        return pd.DataFrame({name: pd.Series(dtype=object) for name in columns})
    work = changes.assign(
        from_m=np.floor(changes["x_m"] / section_m) * section_m,
        direction=np.where(changes["to_lane"] > changes["from_lane"], "left", "right"),
    )
    counts = work.groupby(["from_m", "stream", "direction"]).size().rename("changes").reset_index()
    return counts[columns].sort_values(["from_m", "stream", "direction"], ignore_index=True)


def lane_flows_vph(rec: RunRecords, dist_m: float) -> dict[int, float]:
    """Mean flow (veh/h) on each mainline lane at the cross-section nearest ``dist_m`` along the mainline.

    Over the run from the first time a free-flowing vehicle can reach it (as the throughput is).
    """
    lanes = rec.lane_cross_sections
    if lanes.empty:
        return {}
    nearest = lanes["dist_m"].iloc[int(np.argmin(np.abs(lanes["dist_m"].to_numpy() - dist_m)))]
    first_s = rec.scenario.network.ideal_time_s("main", 0.0, float(nearest))
    at = lanes[(lanes["dist_m"] == nearest) & (lanes["end_s"] > first_s)]
    span_s = float(at["end_s"].max() - max(first_s, float(at["begin_s"].min()))) if len(at) else 0.0
    if span_s <= 0:
        return {}
    counts = at.groupby("lane")["vehicles"].sum()
    return {int(k): float(n) * SECONDS_PER_HOUR / span_s for k, n in counts.items()}


ENTRY_FLOW_M = 500.0
"""The summary reads each lane's demand flow this far after the mainline's entry (the first
cross-section of the default recorder)."""
MERGE_FLOW_M = 200.0
"""... and the flow that reaches the merge this far before MP (after the drivers' own moves)."""


def lane_summary(rec: RunRecords) -> dict[str, Any]:
    """The lane figures ``summary.json`` adds on a multi-lane freeway (nothing on one lane)."""
    geometry = rec.scenario.network
    if not geometry.multilane:
        return {}
    changes = rec.lane_changes
    demanded = max(len(rec.demand), 1)
    main_demanded = max(int((rec.demand["stream"] == "main").sum()), 1)
    moved = moved_left_before_merge(changes)
    out: dict[str, Any] = {
        "main_lanes": geometry.main_lanes,
        "lane_changes": len(changes),
        "lane_changes_per_vehicle": len(changes) / demanded,
        "main_moved_left_before_merge": len(moved),
        "main_moved_left_share": len(moved) / main_demanded,
    }
    places = {"entry": ENTRY_FLOW_M, "merge": geometry.upstream_m - MERGE_FLOW_M}
    for place, dist_m in places.items():
        flows = lane_flows_vph(rec, dist_m)
        for lane, flow in flows.items():
            out[f"lane{lane}_flow_{place}_vph"] = flow
        total = sum(flows.values())
        out[f"merge_lane_share_{place}"] = flows.get(MERGE_LANE, math.nan) / total if total > 0 else math.nan
    return out
