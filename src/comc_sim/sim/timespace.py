"""Time-space measurements from trajectories: Edie's generalised speeds on a grid of cells.

Edie (1963): in a time-space cell, flow = total distance travelled / cell area, density = total
time spent / cell area, so speed = total distance travelled / total time spent. Between two
samples of a vehicle (the run records them every ``trajectory_period_s``) the vehicle is taken to
move at constant speed, and each such segment is cut exactly where it crosses a cell boundary in
time or in space, so a vehicle crossing a boundary counts in both cells with its share.
Pure functions of the ``trajectories`` table; :mod:`comc_sim.plots.runs` draws them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from comc_sim.corridor.network import ACC, MAIN_DOWN, MAIN_UP

CELL_S = 30.0
"""Default cell duration (s): fine enough to follow a shockwave (omega = 58 km/h in 2C crosses a
50 m cell in about 3 s and the 2 km corridor in about 2 minutes)."""

CELL_M = 50.0
"""Default cell length (m)."""

MAX_GAP_FACTOR = 1.5
"""Consecutive samples of one vehicle further apart than this many sampling periods are not
joined (the vehicle left the recorded range, or was teleported)."""


@dataclass(frozen=True)
class Grid:
    """Edges of the cells: time from the run's start, position relative to MP."""

    time_edges_s: np.ndarray
    x_edges_m: np.ndarray

    @classmethod
    def regular(
        cls, start_s: float, end_s: float, from_m: float, to_m: float, cell_s: float, cell_m: float
    ) -> Grid:
        """Cells of ``cell_s`` x ``cell_m`` from ``start_s`` and ``from_m`` (the last may be shorter)."""
        if cell_s <= 0 or cell_m <= 0 or not (end_s > start_s and to_m > from_m):
            raise ValueError(f"empty or inverted grid: {start_s}..{end_s} s, {from_m}..{to_m} m")
        t = np.arange(start_s, end_s, cell_s)
        x = np.arange(from_m, to_m, cell_m)
        return cls(np.append(t, end_s), np.append(x, to_m))


def mainline_samples(traj: pd.DataFrame) -> pd.DataFrame:
    """Samples on the mainline's through lane (upstream, beside the acceleration lane, downstream)."""
    on_main = traj["edge"].isin([MAIN_UP, MAIN_DOWN]) | ((traj["edge"] == ACC) & (traj["lane_index"] == 1))
    return traj.loc[on_main]


def segments(samples: pd.DataFrame, period_s: float) -> tuple[np.ndarray, ...]:
    """(t0, t1, x0, x1) of consecutive samples of a vehicle, at most ``MAX_GAP_FACTOR`` periods apart."""
    s = samples.sort_values(["veh", "time_s"], kind="stable")
    veh = s["veh"].to_numpy()
    t = s["time_s"].to_numpy(dtype=float)
    x = s["x_m"].to_numpy(dtype=float)
    joined = (veh[1:] == veh[:-1]) & (np.diff(t) <= MAX_GAP_FACTOR * period_s + 1e-9) & (np.diff(t) > 0)
    return t[:-1][joined], t[1:][joined], x[:-1][joined], x[1:][joined]


def edie_cells(samples: pd.DataFrame, grid: Grid, period_s: float) -> pd.DataFrame:
    """Distance travelled, time spent and Edie speed in every cell of ``grid``.

    Columns: ``t0_s``, ``t1_s``, ``x0_m``, ``x1_m`` (the cell), ``distance_m``, ``time_s`` (vehicle
    metres and seconds in it), ``speed_mps`` (NaN where nobody was) and ``density_vpm``.
    """
    t0, t1, x0, x1 = segments(samples, period_s)
    te, xe = grid.time_edges_s, grid.x_edges_m
    nt, nx = len(te) - 1, len(xe) - 1
    distance = np.zeros((nt, nx))
    spent = np.zeros((nt, nx))
    if len(t0):
        v = (x1 - x0) / (t1 - t0)
        # Breakpoints of each segment: its ends, the time edges inside it, and the times at which it
        # crosses a position edge. Padded with NaN to a common width, sorted, cut into pieces.
        cuts = [t0[:, None], t1[:, None]]
        dt_max = float(np.max(t1 - t0))
        n_time = math.ceil(dt_max / float(np.min(np.diff(te)))) + 1
        k = np.searchsorted(te, t0, side="right")[:, None] + np.arange(n_time)[None, :]
        tt = te[np.clip(k, 0, len(te) - 1)]
        cuts.append(np.where((k < len(te)) & (tt > t0[:, None]) & (tt < t1[:, None]), tt, np.nan))
        lo, hi = np.minimum(x0, x1), np.maximum(x0, x1)
        n_space = math.ceil(float(np.max(hi - lo)) / float(np.min(np.diff(xe)))) + 1
        j = np.searchsorted(xe, lo, side="right")[:, None] + np.arange(n_space)[None, :]
        xx = xe[np.clip(j, 0, len(xe) - 1)]
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = t0[:, None] + (xx - x0[:, None]) / v[:, None]
        inside = (j < len(xe)) & (xx > lo[:, None]) & (xx < hi[:, None]) & (v[:, None] != 0)
        cuts.append(np.where(inside, tx, np.nan))
        b = np.sort(np.concatenate(cuts, axis=1), axis=1)  # NaN sort last
        start, end = b[:, :-1], b[:, 1:]
        piece = np.isfinite(start) & np.isfinite(end) & (end > start)
        mid_t = 0.5 * (start + end)
        mid_x = x0[:, None] + v[:, None] * (mid_t - t0[:, None])
        it = np.searchsorted(te, mid_t, side="right") - 1
        ix = np.searchsorted(xe, mid_x, side="right") - 1
        keep = piece & (it >= 0) & (it < nt) & (ix >= 0) & (ix < nx)
        dt = np.where(keep, end - start, 0.0)
        np.add.at(spent, (it[keep], ix[keep]), dt[keep])
        np.add.at(distance, (it[keep], ix[keep]), (np.abs(v)[:, None] * dt)[keep])
    area = np.diff(te)[:, None] * np.diff(xe)[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        speed = np.where(spent > 0, distance / spent, np.nan)
    ti, xi = np.meshgrid(np.arange(nt), np.arange(nx), indexing="ij")
    return pd.DataFrame(
        {
            "t0_s": te[ti.ravel()],
            "t1_s": te[ti.ravel() + 1],
            "x0_m": xe[xi.ravel()],
            "x1_m": xe[xi.ravel() + 1],
            "distance_m": distance.ravel(),
            "time_s": spent.ravel(),
            "speed_mps": speed.ravel(),
            "density_vpm": (spent / area).ravel(),
        }
    )


def speed_grid(cells: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time edges s, position edges m, speed m/s as [x, t]) of :func:`edie_cells`, for pcolormesh."""
    t_edges = np.append(np.unique(cells["t0_s"]), cells["t1_s"].max())
    x_edges = np.append(np.unique(cells["x0_m"]), cells["x1_m"].max())
    ordered = cells.sort_values(["t0_s", "x0_m"], kind="stable")
    speed = ordered["speed_mps"].to_numpy().reshape(len(t_edges) - 1, len(x_edges) - 1)
    return t_edges, x_edges, speed.T
