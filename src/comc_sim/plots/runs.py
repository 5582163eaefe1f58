"""Run figures: annotated time-space diagrams (Fig. 7) and speed contours (Fig. 9), from a run's tables.

The annotations come from the run folder (:func:`run_marks`): the plan's positions SC, WP, MP and
EM, the facilitating vehicles, the platoons and one cycle's shock front at omega.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection

from comc_sim.controllers.names import ADAPTIVE_COMC, PAPER_COMC
from comc_sim.planner.inputs import mps_to_kmh
from comc_sim.plots.planner import PAPER_RC
from comc_sim.sim.timespace import MAX_GAP_FACTOR

STREAM_COLOURS = {"main": "black", "ramp": "red"}
"""Line colour per stream (Fig. 7: mainline black, merging vehicles red)."""

FACILITATOR_COLOUR = "C0"
"""F's trajectory."""

PLATOON_COLOURS = ("C1", "C4", "C6", "C2", "C5", "C8")
"""Platoon members, one colour per cycle in turn."""

SPEED_CMAP = "RdYlGn"
"""Colour map of speeds (red slow, green free flow)."""

SPEED_RANGE_KMH = (0.0, 130.0)
"""The one colour scale of every speed figure, so panels compare at a glance."""

CONTROLLER_LABELS = {"base": "base", PAPER_COMC: "CoMC", ADAPTIVE_COMC: "CoMC adaptive"}
"""How controllers are named in titles (others by their registered name)."""

POSITION_LABELS = {"SC": "C0", "WP": "C3", "MP": "0.3", "EM": "C2"}
"""Colour of each labelled position line."""


@dataclass
class Marks:
    """What a time-space diagram annotates: plan positions, roles, one shock front."""

    positions_m: dict[str, float] = field(default_factory=dict)
    """Labelled positions relative to MP (SC, WP, MP, EM)."""
    facilitators: set[str] = field(default_factory=set)
    platoons: list[list[str]] = field(default_factory=list)
    releases_s: list[float] = field(default_factory=list)
    """F's passage of SC in each cycle (the start of its shock front)."""
    omega_mps: float = math.nan
    """Shockwave speed of the plan (eq. 4), positive upstream."""
    t_sw_s: float = math.nan
    """How long the drawn shock front runs (T_sw, eq. 8)."""

    @property
    def sc_m(self) -> float:
        """SC relative to MP (NaN without a plan)."""
        return self.positions_m.get("SC", math.nan)


def run_marks(run_dir: Path) -> Marks:
    """The annotations of a run: the plan from ``summary.json``, EM from ``config.json``, ``cycles``."""
    summary = json.loads((run_dir / "summary.json").read_text())
    plan = summary.get("plan") or {}
    marks = Marks(positions_m={"MP": 0.0})
    config_path = run_dir / "config.json"
    if config_path.exists():
        d_prime = json.loads(config_path.read_text())["scenario"]["planner"]["d_prime_m"]
        marks.positions_m["EM"] = float(d_prime)
    if plan.get("feasible"):
        marks.positions_m["SC"] = -float(plan["d_m"])
        marks.positions_m["WP"] = -float(plan["wait_position_m"])
        marks.omega_mps = float(plan["omega_mps"])
        marks.t_sw_s = float(plan["t_sw_s"])
    cycles_path = run_dir / "cycles.parquet"
    cycles = pd.read_parquet(cycles_path) if cycles_path.exists() else pd.DataFrame()
    if not cycles.empty:  # a CoMC run with no cycle (no plan, or run as the base case) has no columns
        marks.facilitators = set(cycles["facilitator"])
        if "members" in cycles:
            marks.platoons = [str(m).split(",") for m in cycles["members"] if m]
        marks.releases_s = [float(t) for t in cycles["release_s"] if math.isfinite(t)]
    return marks


def run_title(run_dir: Path) -> str:
    """Scenario, controller, driver profile (where the run has one) and seed of a run."""
    summary = json.loads((run_dir / "summary.json").read_text())
    controller = str(summary.get("controller", ""))
    parts = [str(summary.get("scenario", run_dir.name)), CONTROLLER_LABELS.get(controller, controller)]
    if summary.get("behaviour"):
        parts.append(str(summary["behaviour"]))
    parts.append(f"seed {summary.get('seed', '?')}")
    return " ".join(p for p in parts if p)


def _segments(rows: pd.DataFrame, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Line segments (n, 2, 2) between consecutive samples of each vehicle, and their mean speeds."""
    s = rows.sort_values(["veh", "time_s"], kind="stable")
    veh, t, x, v = (s[c].to_numpy() for c in ("veh", "time_s", "x_m", "speed_mps"))
    joined = (veh[1:] == veh[:-1]) & (np.diff(t) <= MAX_GAP_FACTOR * period_s + 1e-9)
    pts = np.stack([t, x], axis=1)
    segs = np.stack([pts[:-1], pts[1:]], axis=1)[joined]
    return segs, 0.5 * (v[:-1] + v[1:])[joined]


def draw_timespace(
    ax: Axes,
    traj: pd.DataFrame,
    window_s: tuple[float, float],
    marks: Marks | None = None,
    colour_by: str = "role",
    period_s: float = 1.0,
) -> LineCollection | None:
    """Trajectories in ``window_s`` onto ``ax``; returns the speed-coloured lines when ``colour_by="speed"``.

    ``colour_by="role"``: mainline black, ramp red, F thick blue, each platoon in a colour of its own.
    """
    marks = marks or Marks()
    part = traj[traj["time_s"].between(*window_s)]
    speed_lines = None
    if colour_by == "speed":
        segs, v = _segments(part, period_s)
        speed_lines = LineCollection(list(segs), cmap=SPEED_CMAP, linewidths=0.6)
        speed_lines.set_array(np.asarray([mps_to_kmh(float(s)) for s in v]))
        speed_lines.set_clim(*SPEED_RANGE_KMH)
        ax.add_collection(speed_lines)
    else:
        colour = {
            veh: PLATOON_COLOURS[i % len(PLATOON_COLOURS)] for i, p in enumerate(marks.platoons) for veh in p
        }
        for stream in ("main", "ramp"):
            segs, _ = _segments(part[part["stream"] == stream], period_s)
            ax.add_collection(LineCollection(list(segs), colors=STREAM_COLOURS[stream], linewidths=0.4))
        for veh, one in part[part["veh"].isin(colour.keys())].groupby("veh"):
            ax.plot(one["time_s"], one["x_m"], color=colour[str(veh)], lw=0.9)
        for _veh, one in part[part["veh"].isin(marks.facilitators)].groupby("veh"):
            ax.plot(one["time_s"], one["x_m"], color=FACILITATOR_COLOUR, lw=1.8)
    for label, x in marks.positions_m.items():
        ax.axhline(x, color=POSITION_LABELS.get(label, "0.5"), lw=0.7, ls="--")
        ax.annotate(label, (1.0, x), xycoords=("axes fraction", "data"), xytext=(3, 0),
                    textcoords="offset points", va="center", fontsize=7)  # fmt: skip
    shown = [t for t in marks.releases_s if window_s[0] <= t <= window_s[1]]
    if shown and math.isfinite(marks.omega_mps):
        t0, x0 = shown[0], marks.sc_m
        t1 = min(t0 + marks.t_sw_s, window_s[1])
        ax.plot([t0, t1], [x0, x0 - marks.omega_mps * (t1 - t0)], color="C4", lw=1.4, ls=":",
                label=f"shock front at omega = {mps_to_kmh(marks.omega_mps):.0f} km/h")  # fmt: skip
    ax.set_xlim(*window_s)
    ax.set_ylim(
        float(traj["x_m"].min()) if len(traj) else -1500.0, float(traj["x_m"].max()) if len(traj) else 500.0
    )
    return speed_lines


def plot_trajectories(
    traj: pd.DataFrame,
    window_s: tuple[float, float],
    output: Path,
    title: str = "",
    marks: Marks | None = None,
    colour_by: str = "role",
) -> None:
    """An annotated time-space diagram of one run over ``window_s``."""
    with plt.rc_context(PAPER_RC):
        fig, ax = plt.subplots(figsize=(7.2, 3.6))
        lines = draw_timespace(ax, traj, window_s, marks, colour_by)
        if lines is not None:
            fig.colorbar(lines, ax=ax, label="speed (km/h)")
        elif marks is not None and marks.facilitators:
            ax.plot([], [], color=FACILITATOR_COLOUR, lw=1.8, label="F")
            ax.plot([], [], color=PLATOON_COLOURS[0], lw=0.9, label="platoon (a colour per cycle)")
        ax.plot([], [], color="black", lw=0.6, label="mainline")
        ax.plot([], [], color="red", lw=0.6, label="ramp")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=5, frameon=False)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("position relative to MP (m)")
        ax.set_title(title, loc="left")
        fig.savefig(output)
        plt.close(fig)


def draw_speed_contour(
    ax: Axes, t_edges_s: np.ndarray, x_edges_m: np.ndarray, speed_mps: np.ndarray
) -> object:
    """Speeds (m/s, shaped [x, t]) on their cell edges, in km/h on the common scale."""
    return ax.pcolormesh(
        t_edges_s / 60.0, x_edges_m, speed_mps * 3.6, cmap=SPEED_CMAP,
        vmin=SPEED_RANGE_KMH[0], vmax=SPEED_RANGE_KMH[1], shading="flat",
    )  # fmt: skip


def loop_grid(cs: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cross-section loops' speeds as cells: intervals begin_s..end_s, between loop midpoints."""
    grid = cs.pivot_table(index="dist_m", columns="begin_s", values="speed_mps", aggfunc="mean")
    begins = np.asarray(grid.columns, dtype=float)
    period = float(cs["end_s"].max() - cs["begin_s"].max()) if "end_s" in cs else float(np.diff(begins).min())
    t_edges = np.append(begins, begins[-1] + period)
    dists = np.asarray(grid.index, dtype=float)
    half = np.diff(dists).min() / 2 if len(dists) > 1 else 50.0
    x_edges = np.append(dists - half, dists[-1] + half)
    return t_edges, x_edges, grid.to_numpy()


def plot_contour(
    t_edges_s: np.ndarray,
    x_edges_m: np.ndarray,
    speed_mps: np.ndarray,
    output: Path,
    title: str,
    y_label: str,
) -> None:
    """A speed contour of one run (Edie cells from trajectories, or the cross-section loops)."""
    with plt.rc_context(PAPER_RC):
        fig, ax = plt.subplots(figsize=(7.2, 3.4))
        mesh = draw_speed_contour(ax, t_edges_s, x_edges_m, speed_mps)
        fig.colorbar(mesh, ax=ax, label="speed (km/h)")  # type: ignore[arg-type]
        ax.grid(False)
        ax.set_xlabel("time (min)")
        ax.set_ylabel(y_label)
        ax.set_title(title, loc="left")
        fig.savefig(output)
        plt.close(fig)


def plot_lane_contours(lane_cs: pd.DataFrame, main_up_m: float, output: Path, title: str) -> None:
    """One speed contour per mainline lane, from a multi-lane run's ``lane_cross_sections`` (loops).

    Lane 0, the merge lane, at the bottom; positions relative to MP (the entry ``main_up_m`` upstream).
    """
    lanes = sorted(int(k) for k in lane_cs["lane"].unique())
    with plt.rc_context(PAPER_RC):
        fig, axes = plt.subplots(
            len(lanes), 1, figsize=(7.2, 2.2 * len(lanes) + 0.6), sharex=True, squeeze=False
        )
        mesh = None
        for ax, lane in zip(axes[::-1, 0], lanes, strict=True):
            t_edges, x_edges, speed = loop_grid(lane_cs[lane_cs["lane"] == lane])
            mesh = draw_speed_contour(ax, t_edges, x_edges - main_up_m, speed)
            ax.grid(False)
            ax.set_ylabel(f"lane {lane}: x (m)")
        axes[-1, 0].set_xlabel("time (min)")
        axes[0, 0].set_title(title, loc="left")
        fig.colorbar(mesh, ax=axes[:, 0].tolist(), label="speed (km/h)")  # type: ignore[arg-type]
        fig.savefig(output)
        plt.close(fig)
