"""Run figures: Fig. 7-style trajectories and Fig. 9-style speed contour, from a run's tables."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

STREAM_COLOURS = {"main": "black", "ramp": "red"}
"""Line colour per stream (Fig. 7: mainline black, merging vehicles red)."""


def plot_trajectories(
    traj: pd.DataFrame, window_s: tuple[float, float], output: Path, title: str = ""
) -> None:
    """Position (relative to MP) over time of every vehicle in ``window_s``."""
    start_s, end_s = window_s
    part = traj[(traj["time_s"] >= start_s) & (traj["time_s"] <= end_s)]
    fig, ax = plt.subplots(figsize=(10, 5))
    for stream in ("main", "ramp"):
        rows = part[part["stream"] == stream].sort_values(["veh", "time_s"])
        for _veh, one in rows.groupby("veh", sort=False):
            ax.plot(one["time_s"], one["x_m"], color=STREAM_COLOURS[stream], linewidth=0.6)
    ax.axhline(0.0, color="grey", linewidth=0.5, linestyle="--")
    ax.set_xlim(start_s, end_s)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position relative to MP (m)")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(output, dpi=150)
    plt.close(fig)


def plot_contour(cs: pd.DataFrame, output: Path, title: str = "") -> None:
    """Mean cross-section speed (km/h) over time and mainline distance."""
    grid = cs.pivot_table(index="dist_m", columns="begin_s", values="speed_kmh", aggfunc="mean")
    fig, ax = plt.subplots(figsize=(10, 5))
    times_min = np.asarray(grid.columns, dtype=float) / 60.0
    mesh = ax.pcolormesh(
        times_min, np.asarray(grid.index, dtype=float), grid.to_numpy(), cmap="RdYlGn", vmin=0, vmax=130,
        shading="nearest",
    )  # fmt: skip
    fig.colorbar(mesh, ax=ax, label="speed (km/h)")
    ax.set_xlabel("time (min)")
    ax.set_ylabel("distance along the mainline (m)")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(output, dpi=150)
    plt.close(fig)
