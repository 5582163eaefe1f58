"""Report figures of a batch: Fig. 7 trajectories, Fig. 8 changes, Fig. 9 contours, Figs. 5-6."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from comc_sim.planner_inputs import load_paper
from comc_sim.plots.planner import PAPER_RC, plot_capacity, plot_vc_curve
from comc_sim.plots.runs import STREAM_COLOURS

WINDOW_S = 300.0
"""Length of the Fig. 7 trajectory window (five minutes, as in the paper)."""

CASE_LABEL = {"base": "base", "comc": "CoMC"}
"""How the controllers are named in figures."""

STREAM_STYLE = {"mainline": "0.2", "ramp": "C3", "overall": "C0"}
"""Bar colour per stream in Fig. 8."""


def trajectory_window(duration_s: float) -> tuple[float, float]:
    """A five-minute window in the middle of the horizon, after the corridor has filled."""
    start = max(min(duration_s / 2 - WINDOW_S / 2, duration_s - WINDOW_S), 0.0)
    return start, start + WINDOW_S


def _run_dir(batch_dir: Path, scenario: str, controller: str, seed: int) -> Path:
    return batch_dir / "runs" / f"{scenario}-{controller}-s{seed}"


def plot_trajectory_pair(batch_dir: Path, scenario: str, seed: int, duration_s: float, out: Path) -> Path:
    """Fig. 7 for one scenario: base above, CoMC below, the same five minutes, mainline black, ramp red."""
    window = trajectory_window(duration_s)
    with plt.rc_context(PAPER_RC):
        fig, axes = plt.subplots(2, 1, figsize=(7.0, 5.2), sharex=True, sharey=True)
        for ax, controller in zip(axes, ("base", "comc"), strict=True):
            path = _run_dir(batch_dir, scenario, controller, seed) / "trajectories.parquet"
            traj = pd.read_parquet(path, columns=["time_s", "veh", "stream", "x_m"])
            part = traj[traj["time_s"].between(*window)]
            for stream in ("main", "ramp"):
                rows = part[part["stream"] == stream].sort_values(["veh", "time_s"])
                for _veh, one in rows.groupby("veh", sort=False):
                    ax.plot(one["time_s"], one["x_m"], color=STREAM_COLOURS[stream], lw=0.45)
            ax.axhline(0.0, color="0.5", lw=0.6, ls="--")
            ax.set_title(f"{scenario} {CASE_LABEL[controller]} (seed {seed})", loc="left")
            ax.set_ylabel("position to MP (m)")
            ax.set_xlim(*window)
            ax.set_ylim(-1500, 500)
        axes[-1].set_xlabel("time (s)")
        fig.savefig(out)
        plt.close(fig)
    return out


def plot_delay_change(changes: pd.DataFrame, out: Path) -> Path:
    """Fig. 8: change of travel time and delay with CoMC against base, per scenario and stream.

    Bars are ours; black ticks mark the paper's changes.
    """
    scenarios = sorted(changes["scenario"].unique())
    streams = ("mainline", "ramp", "overall")
    x = np.arange(len(scenarios))
    width = 0.26
    with plt.rc_context(PAPER_RC):
        fig, axes = plt.subplots(1, 2, figsize=(7.2, 2.8), sharey=False)
        for ax, measure, title in zip(axes, ("travel_time", "delay"), ("travel time", "delay"), strict=True):
            part = changes[changes["measure"] == measure]
            for i, stream in enumerate(streams):
                rows = part[part["stream"] == stream].set_index("scenario").reindex(scenarios)
                pos = x + (i - 1) * width
                ax.bar(pos, rows["change_pct"], width, color=STREAM_STYLE[stream], label=stream)
                ax.scatter(pos, rows["paper_change_pct"], marker="_", s=90, color="k", zorder=3, lw=1.5)
            ax.axhline(0, color="k", lw=0.6)
            ax.set_xticks(x, scenarios)
            ax.set_title(f"change in {title} (%)")
        handles, labels = axes[0].get_legend_handles_labels()
        paper = axes[0].scatter([], [], marker="_", s=90, color="k", lw=1.5)
        fig.tight_layout(rect=(0, 0, 1, 0.9))
        fig.legend(
            [*handles, paper], [*labels, "paper"], loc="upper center", ncol=4, frameon=False,
            bbox_to_anchor=(0.5, 1.0),
        )  # fmt: skip
        fig.savefig(out)
        plt.close(fig)
    return out


def plot_contour_grid(batch_dir: Path, scenarios: list[str], seed: int, out: Path) -> Path:
    """Fig. 9: mainline speed contours (5-minute cross-section means), a row per scenario."""
    with plt.rc_context(PAPER_RC):
        fig, axes = plt.subplots(
            len(scenarios),
            2,
            figsize=(7.2, 1.7 * len(scenarios) + 0.6),
            sharex=True,
            sharey=True,
            squeeze=False,
        )
        mesh = None
        for row, scenario in enumerate(scenarios):
            for col, controller in enumerate(("base", "comc")):
                ax = axes[row][col]
                cs = pd.read_parquet(
                    _run_dir(batch_dir, scenario, controller, seed) / "cross_sections.parquet"
                )
                grid = cs.pivot_table(index="dist_m", columns="begin_s", values="speed_kmh", aggfunc="mean")
                mesh = ax.pcolormesh(
                    np.asarray(grid.columns, dtype=float) / 60.0,
                    np.asarray(grid.index, dtype=float),
                    grid.to_numpy(),
                    cmap="RdYlGn",
                    vmin=0,
                    vmax=130,
                    shading="nearest",
                )
                ax.set_title(f"{scenario} {CASE_LABEL[controller]}", loc="left")
                ax.grid(False)
                if col == 0:
                    ax.set_ylabel("mainline (m)")
        for ax in axes[-1]:
            ax.set_xlabel("time (min)")
        fig.tight_layout()
        if mesh is not None:
            fig.colorbar(mesh, ax=axes, label="speed (km/h)", shrink=0.8)
        fig.savefig(out)
        plt.close(fig)
    return out


SPLIT_COLOURS = {
    "approach": "0.55",
    "formation": "C0",
    "wait_f": "C3",
    "release": "C2",
    "merge": "C4",
    "downstream": "C1",
}
"""Colour of each part of the ramp delay in the stacked bars."""


def plot_ramp_split(split: pd.DataFrame, out: Path) -> Path:
    """Stacked bars per scenario: the measured ramp delay's parts (left) beside the model's (right)."""
    scenarios = list(split["scenario"])
    x = np.arange(len(scenarios))
    width = 0.38
    with plt.rc_context(PAPER_RC):
        fig, ax = plt.subplots(figsize=(7.2, 3.2))
        for offset, prefix, hatch in ((-width / 2, "", None), (width / 2, "model_", "//")):
            bottom = np.zeros(len(scenarios))
            for part, colour in SPLIT_COLOURS.items():
                values = split[f"{prefix}{part}"].to_numpy(dtype=float)
                ax.bar(
                    x + offset, values, width, bottom=bottom, color=colour, hatch=hatch,
                    edgecolor="white", lw=0.4, label=part if not prefix else None,
                )  # fmt: skip
                bottom = bottom + values
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xticks(x, [f"{s}\nSUMO | model" for s in scenarios])
        ax.set_ylabel("ramp delay per vehicle (s)")
        ax.legend(ncol=3, frameon=False, loc="upper left")
        fig.tight_layout()
        fig.savefig(out)
        plt.close(fig)
    return out


def report_figures(
    batch_dir: Path, runs: pd.DataFrame, changes: pd.DataFrame, split: pd.DataFrame | None = None
) -> dict[str, list[str]]:
    """Draw every report figure into ``batch_dir``; return {section title: [file names]}."""
    images: dict[str, list[str]] = {}
    if split is not None and not split.empty:
        plot_ramp_split(split, batch_dir / "ramp_delay_split.png")
        images["Ramp delay split: measured (left) and the model's (right, hatched), per scenario"] = [
            "ramp_delay_split.png"
        ]
    pairs = sorted(
        (str(scenario), int(str(seed)))
        for (scenario, seed), group in runs.groupby(["scenario", "seed"])
        if {"base", "comc"} <= set(group["controller"])
    )
    first_seed: dict[str, int] = {}
    for scenario, seed in pairs:
        first_seed.setdefault(scenario, seed)
    duration = float(runs["duration_s"].max()) if "duration_s" in runs else 7200.0
    fig7 = []
    for scenario, seed in first_seed.items():
        name = f"fig7_trajectories_{scenario}.png"
        plot_trajectory_pair(batch_dir, scenario, seed, duration, batch_dir / name)
        fig7.append(name)
    if fig7:
        images["Fig. 7: trajectories, five minutes (mainline black, ramp red)"] = fig7
    if not changes.empty:
        plot_delay_change(changes, batch_dir / "fig8_changes.png")
        images["Fig. 8: change in travel time and delay with CoMC (bars: ours, ticks: paper)"] = [
            "fig8_changes.png"
        ]
    if first_seed:
        seed = min(first_seed.values())
        scenarios = [s for s, sd in first_seed.items() if sd == seed]
        plot_contour_grid(batch_dir, scenarios, seed, batch_dir / "fig9_speed_contours.png")
        images[f"Fig. 9: mainline speed contours (seed {seed})"] = ["fig9_speed_contours.png"]
    paper = load_paper()
    plot_vc_curve(paper.params, 1800, 500, batch_dir / "fig5_vc_curve.png")
    plot_capacity(paper.params, batch_dir / "fig6_capacity.png", paper.table4)
    images["Planner: Fig. 5 (D_opt against v_C, 2C) and Fig. 6 (largest ramp flow CoMC serves)"] = [
        "fig5_vc_curve.png",
        "fig6_capacity.png",
    ]
    return images
