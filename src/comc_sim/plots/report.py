"""Report figures of a batch: Fig. 7 trajectories, Fig. 8 changes, Fig. 9 contours, Figs. 5-6."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes

from comc_sim.controllers.names import ADAPTIVE_COMC, PAPER_COMC
from comc_sim.planner.inputs import load_paper
from comc_sim.plots.planner import PAPER_RC, plot_capacity, plot_vc_curve
from comc_sim.plots.runs import (
    FACILITATOR_COLOUR,
    PLATOON_COLOURS,
    draw_speed_contour,
    draw_timespace,
    run_marks,
    run_title,
)
from comc_sim.sim.timespace import CELL_M, CELL_S, Grid, edie_cells, mainline_samples, speed_grid

WINDOW_S = 300.0
"""Length of the Fig. 7 trajectory window (five minutes, as in the paper)."""

CASE_LABEL = {"base": "base", PAPER_COMC: "CoMC", ADAPTIVE_COMC: "CoMC adaptive"}
"""How the controllers are named in figures."""

STREAM_STYLE = {"mainline": "0.2", "ramp": "C3", "overall": "C0"}
"""Bar colour per stream in Fig. 8."""


def trajectory_window(duration_s: float) -> tuple[float, float]:
    """A five-minute window in the middle of the horizon, after the corridor has filled."""
    start = max(min(duration_s / 2 - WINDOW_S / 2, duration_s - WINDOW_S), 0.0)
    return start, start + WINDOW_S


def _run_dir(batch_dir: Path, scenario: str, controller: str, seed: int) -> Path:
    plain = batch_dir / "runs" / f"{scenario}-{controller}-s{seed}"
    if plain.exists():
        return plain
    # a batch with a behaviours axis keys its runs SCENARIO-BEHAVIOUR-CONTROLLER-sSEED
    keyed = sorted((batch_dir / "runs").glob(f"{scenario}-*-{controller}-s{seed}"))
    return keyed[0] if keyed else plain


def plot_trajectory_pair(batch_dir: Path, scenario: str, seed: int, duration_s: float, out: Path) -> Path:
    """Fig. 7 for one scenario: base above, CoMC below, the same five minutes, annotated.

    Mainline black, ramp red; with CoMC the plan's SC, WP, MP and EM, F (blue), each platoon in a
    colour of its own and one cycle's shock front at omega (:func:`comc_sim.plots.runs.draw_timespace`).
    """
    window = trajectory_window(duration_s)
    with plt.rc_context(PAPER_RC):
        fig, axes = plt.subplots(2, 1, figsize=(7.0, 5.6), sharex=True, sharey=True)
        for ax, controller in zip(axes, ("base", PAPER_COMC), strict=True):
            run_dir = _run_dir(batch_dir, scenario, controller, seed)
            traj = pd.read_parquet(run_dir / "trajectories.parquet")
            draw_timespace(ax, traj, window, run_marks(run_dir))
            ax.set_title(run_title(run_dir), loc="left")
            ax.set_ylabel("position to MP (m)")
        axes[-1].set_xlabel("time (s)")
        legend = [("black", 0.6, "mainline"), ("red", 0.6, "ramp"), (FACILITATOR_COLOUR, 1.8, "F")]
        legend.append((PLATOON_COLOURS[0], 0.9, "platoon (a colour per cycle)"))
        handles = [axes[-1].plot([], [], color=c, lw=w, label=label)[0] for c, w, label in legend]
        handles += axes[-1].plot([], [], color="C4", lw=1.4, ls=":", label="shock front at omega from SC")
        fig.legend(handles=handles, loc="lower center", ncol=5, frameon=False, bbox_to_anchor=(0.5, -0.04))
        fig.savefig(out)
        plt.close(fig)
    return out


def _change_bars(ax: Axes, part: pd.DataFrame, scenarios: list[str], controllers: list[str]) -> None:
    """One panel of Fig. 8: a bar per stream and controller (ALINEA hatched), the paper's ticks."""
    streams = ("mainline", "ramp", "overall")
    x = np.arange(len(scenarios))
    width = 0.78 / (len(streams) * len(controllers))
    for i, stream in enumerate(streams):
        for k, controller in enumerate(controllers):
            mine = part[(part["stream"] == stream) & (part["controller"] == controller)]
            rows = mine.set_index("scenario").reindex(scenarios)
            pos = x - 0.39 + width * (i * len(controllers) + k + 0.5)
            hatched = controller == "alinea"
            ax.bar(
                pos, rows["change_pct"], width, color=STREAM_STYLE[stream], hatch="////" if hatched else None,
                alpha=0.55 if hatched else 1.0, label=f"{stream} (ALINEA)" if hatched else stream,
            )  # fmt: skip
            if controller == PAPER_COMC:
                ax.scatter(pos, rows["paper_change_pct"], marker="_", s=90, color="k", zorder=3, lw=1.5)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xticks(x, scenarios)


def plot_delay_change(changes: pd.DataFrame, out: Path) -> Path:
    """Fig. 8: change of travel time and delay against base, per scenario and stream.

    Bars are ours (CoMC solid, ALINEA hatched where the batch has it); black ticks mark the
    paper's changes with CoMC.
    """
    scenarios = sorted(changes["scenario"].unique())
    controllers = [c for c in (PAPER_COMC, ADAPTIVE_COMC, "alinea") if c in set(changes["controller"])]
    with plt.rc_context(PAPER_RC):
        fig, axes = plt.subplots(1, 2, figsize=(7.2, 2.8), sharey=False)
        for ax, measure, title in zip(axes, ("travel_time", "delay"), ("travel time", "delay"), strict=True):
            _change_bars(ax, changes[changes["measure"] == measure], scenarios, controllers)
            ax.set_title(f"change in {title} (%)")
        handles, labels = axes[0].get_legend_handles_labels()
        paper = axes[0].scatter([], [], marker="_", s=90, color="k", lw=1.5)
        fig.tight_layout(rect=(0, 0, 1, 0.88))
        fig.legend(
            [*handles, paper], [*labels, "paper (CoMC)"], loc="upper center", ncol=4, frameon=False,
            bbox_to_anchor=(0.5, 1.0),
        )  # fmt: skip
        fig.savefig(out)
        plt.close(fig)
    return out


def edie_grid(run_dir: Path, cell_s: float = CELL_S, cell_m: float = CELL_M) -> tuple[np.ndarray, ...]:
    """Edie speeds of a run's mainline over its whole horizon and recorded range (cell edges, speeds)."""
    run = json.loads((run_dir / "config.json").read_text())["scenario"]["run"]
    grid = Grid.regular(
        0.0, float(run["duration_s"]), float(run["trajectory_from_m"]), float(run["trajectory_to_m"]),
        cell_s, cell_m,
    )  # fmt: skip
    traj = pd.read_parquet(run_dir / "trajectories.parquet")
    return speed_grid(edie_cells(mainline_samples(traj), grid, float(run["trajectory_period_s"])))


def plot_contour_grid(batch_dir: Path, scenarios: list[str], seed: int, out: Path) -> Path:
    """Fig. 9: mainline speed contours from the trajectories (Edie, 30 s x 50 m), a row per scenario.

    One colour scale for every panel (``SPEED_RANGE_KMH``), base left, CoMC right.
    """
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
            for col, controller in enumerate(("base", PAPER_COMC)):
                ax = axes[row][col]
                run_dir = _run_dir(batch_dir, scenario, controller, seed)
                mesh = draw_speed_contour(ax, *edie_grid(run_dir))
                ax.set_title(run_title(run_dir), loc="left")
                ax.grid(False)
                if col == 0:
                    ax.set_ylabel("to MP (m)")
        for ax in axes[-1]:
            ax.set_xlabel("time (min)")
        fig.tight_layout()
        if mesh is not None:
            fig.colorbar(mesh, ax=axes, label="speed (km/h)", shrink=0.8)  # type: ignore[arg-type]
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
        if {"base", PAPER_COMC} <= set(group["controller"])
    )
    first_seed: dict[str, int] = {}
    for scenario, seed in pairs:
        first_seed.setdefault(scenario, seed)
    duration = float(runs["duration_s"].max()) if "duration_s" in runs else 7200.0
    fig7 = []
    for scenario, seed in first_seed.items():
        name = f"fig7_trajectories_{scenario}_seed{seed}.png"
        plot_trajectory_pair(batch_dir, scenario, seed, duration, batch_dir / name)
        fig7.append(name)
    if fig7:
        images[
            (
                "Fig. 7: trajectories, five minutes (mainline black, ramp red; CoMC: F blue, platoons "
                "coloured, SC/WP/MP/EM dashed, shock front dotted)"
            )
        ] = fig7
    if not changes.empty:
        plot_delay_change(changes, batch_dir / "fig8_changes.png")
        images["Fig. 8: change in travel time and delay with CoMC (bars: ours, ticks: paper)"] = [
            "fig8_changes.png"
        ]
    if first_seed:
        seed = min(first_seed.values())
        scenarios = [s for s, sd in first_seed.items() if sd == seed]
        fig9 = f"fig9_speed_contours_seed{seed}.png"
        plot_contour_grid(batch_dir, scenarios, seed, batch_dir / fig9)
        title = f"Fig. 9: mainline speed contours, Edie speeds in 30 s x 50 m cells (seed {seed})"
        images[title] = [fig9]
    paper = load_paper()
    plot_vc_curve(paper.params, 1800, 500, batch_dir / "fig5_vc_curve.png")
    plot_capacity(paper.params, batch_dir / "fig6_capacity.png", paper.table4)
    images["Planner: Fig. 5 (D_opt against v_C, 2C) and Fig. 6 (largest ramp flow CoMC serves)"] = [
        "fig5_vc_curve.png",
        "fig6_capacity.png",
    ]
    return images
