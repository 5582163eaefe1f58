"""Lane-level measurements of a run on a multi-lane freeway: lane changes and the flow on each lane.

Lanes are mainline lanes, counted from the right: 0 is the merge lane the acceleration lane joins,
-1 the acceleration lane itself (:meth:`CorridorGeometry.main_lane_of`). Positions are x_m, signed
from MP. A one-lane run has none of these (SUMO is not asked for its lane changes there).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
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


Path = tuple[np.ndarray, np.ndarray]
"""A vehicle's trajectory: times (s) and positions (m from MP)."""


@dataclass(frozen=True)
class CycleWindow:
    """One released CoMC cycle as SUMO recorded it: from F's passage of SC to its EM."""

    cycle: int
    start_s: float
    end_s: float
    facilitator: Path
    leader: Path | None
    """The vehicle ahead of F on the merge lane at SC (None: nobody in the trajectory window)."""

    def x_m(self, path: Path | None, t_s: float, missing: float) -> float:
        """Position on ``path`` at ``t_s`` (linear between records), ``missing`` without a path."""
        return float(np.interp(t_s, *path)) if path is not None else missing


def cycle_windows(
    trajectories: pd.DataFrame, cycles: pd.DataFrame, em_after_mp_m: float
) -> list[CycleWindow]:
    """Each released cycle's window, F's path and its leader's at SC, from the run's 1 s trajectories.

    ``cycles``: the controller's ``cycles`` table; ``em_after_mp_m``: d'. F's EM is its planned
    passage of MP plus d' at v_C. The trajectory window must hold SC.
    """
    traj = trajectories.assign(
        lane=np.where(
            trajectories["edge"] == "acc", trajectories["lane_index"] - 1, trajectories["lane_index"]
        )
    )
    paths = {
        str(veh): (t["time_s"].to_numpy(float), t["x_m"].to_numpy(float))
        for veh, t in traj.sort_values("time_s").groupby("veh")
    }
    on_merge_lane = traj[traj["lane"] == MERGE_LANE]
    released = cycles[(cycles["platoon_size"] > 0) & cycles["release_s"].notna()]
    out = []
    for cycle, f_id, t0, f_mp_s, v_c_kmh in zip(
        released["cycle"], released["facilitator"], released["release_s"].to_numpy(float),
        released["facilitator_mp_planned_s"].to_numpy(float), released["planned_v_c_kmh"].to_numpy(float),
        strict=True,
    ):  # fmt: skip
        f = paths.get(str(f_id))
        if f is None or not (f[0] >= t0).any():
            continue
        k = int(np.argmax(f[0] >= t0))  # F's first record from SC on
        now = on_merge_lane[(on_merge_lane["time_s"] == f[0][k]) & (on_merge_lane["x_m"] > f[1][k])]
        leader = paths[str(now["veh"].iloc[int(np.argmin(now["x_m"].to_numpy(float)))])] if len(now) else None
        out.append(CycleWindow(int(cycle), float(t0), f_mp_s + em_after_mp_m / (v_c_kmh / 3.6), f, leader))
    return out


def _changes_in_windows(
    changes: pd.DataFrame, windows: list[CycleWindow], inside: Callable[[CycleWindow, float, float], bool]
) -> pd.DataFrame:
    """The ``changes`` made in a window where ``inside(window, t, x)`` holds, with the window's cycle."""
    rows = []
    for w in windows:
        during = changes[(changes["time_s"] >= w.start_s) & (changes["time_s"] <= w.end_s)]
        for t, veh, x in zip(
            during["time_s"].to_numpy(float), during["veh"], during["x_m"].to_numpy(float), strict=True
        ):
            if inside(w, t, x):
                rows.append({"cycle": w.cycle, "time_s": t, "veh": veh, "x_m": x,
                             "facilitator_x_m": w.x_m(w.facilitator, t, math.nan),
                             "leader_x_m": w.x_m(w.leader, t, math.inf)})  # fmt: skip
    return pd.DataFrame(rows, columns=["cycle", "time_s", "veh", "x_m", "facilitator_x_m", "leader_x_m"])


PROTECTED_AHEAD_M = 600.0
"""How far ahead of F the controller protects its gap at most (m; CoMC's ``lanes.PROTECT_MAX_M``)."""


def changes_into_gaps(
    changes: pd.DataFrame, windows: list[CycleWindow], em_x_m: float, ahead_m: float = PROTECTED_AHEAD_M
) -> pd.DataFrame:
    """SUMO's own record of the changes into CoMC's protected gaps (docs/multilane.md).

    Every change from lane 1 into the merge lane, from F's passage of SC to its EM, between F and
    the vehicle ahead of F on the merge lane at SC (at most ``ahead_m`` ahead of F) and upstream of
    EM (``em_x_m``, d' past MP), where control ends. ``changes``: the run's ``lane_changes``.
    """
    into = changes[
        (changes["from_lane"] == MERGE_LANE + 1)
        & (changes["to_lane"] == MERGE_LANE)
        & (changes["x_m"] <= em_x_m)
    ]

    def inside(w: CycleWindow, t: float, x: float) -> bool:
        x_f = w.x_m(w.facilitator, t, math.nan)
        return x_f < x < min(w.x_m(w.leader, t, math.inf), x_f + ahead_m)

    return _changes_in_windows(into, windows, inside)


FOLLOWERS_M = 500.0
"""How far behind F a merge-lane vehicle's move to lane 1 counts as avoiding F's slowdown (m)."""


def followers_moved_left(changes: pd.DataFrame, windows: list[CycleWindow]) -> pd.DataFrame:
    """Merge-lane vehicles behind F (up to ``FOLLOWERS_M``) that moved to lane 1 upstream of MP, SC to EM.

    They avoid F's slowdown; CoMC lets them (docs/multilane.md). The controller's own requests (SUMO's
    reason "traci": the courtesy moves) are not among them.
    """
    left = changes[
        (changes["from_lane"] == MERGE_LANE) & (changes["to_lane"] == MERGE_LANE + 1) & (changes["x_m"] < 0)
        & ~changes["reason"].str.contains("traci")
    ]  # fmt: skip
    return _changes_in_windows(
        left, windows, lambda w, t, x: -FOLLOWERS_M < x - w.x_m(w.facilitator, t, math.nan) < 0
    )
