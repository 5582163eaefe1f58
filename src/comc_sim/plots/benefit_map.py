"""Benefit-map figure: change in overall delay with CoMC, per profile, with Fig. 6's boundary."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.colors import TwoSlopeNorm
from matplotlib.patches import Rectangle

from comc_sim.plots.planner import PAPER_RC


def plot_benefit_map(
    table: pd.DataFrame,
    curve: tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]] | None,
    out: Path,
    v_crit_kmh: float = 75.0,
    backlog_share: float = 0.05,
    curve_label: str = "max ramp flow (Fig. 6)",
) -> Path:
    """One heatmap per profile and CoMC variant: CoMC - base overall delay (%), breakdowns hatched.

    Panels by the table's ``panel`` column (profile, and variant); infeasible cells marked, and the
    ``f`` and ``q`` of its ``marks`` column (``backlog_share`` names q's threshold); ``curve``: the
    planner's largest ramp flow (None: not drawn).
    """
    panels = sorted(table["panel"].unique())
    mains = np.array(sorted(table["main_vph"].unique()))
    ramps = np.array(sorted(table["ramp_vph"].unique()))
    step_m = float(np.diff(mains).min()) if len(mains) > 1 else 200.0
    step_r = float(np.diff(ramps).min()) if len(ramps) > 1 else 100.0
    edges_m = np.append(mains - step_m / 2, mains[-1] + step_m / 2)
    edges_r = np.append(ramps - step_r / 2, ramps[-1] + step_r / 2)
    values = table["change_overall_delay_pct"].to_numpy(dtype=float)
    vmax = max(100.0, float(np.nanmax(values)) if np.isfinite(values).any() else 100.0)
    norm = TwoSlopeNorm(vmin=-100.0, vcenter=0.0, vmax=vmax)
    with plt.rc_context(PAPER_RC):
        fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.2), squeeze=False)
        mesh = None
        for ax, panel in zip(axes[0], panels, strict=True):
            frame = table[table["panel"] == panel]
            grid = np.full((len(ramps), len(mains)), np.nan)
            for _, r in frame.iterrows():
                i, j = int(np.searchsorted(ramps, r["ramp_vph"])), int(np.searchsorted(mains, r["main_vph"]))
                x, y = float(r["main_vph"]), float(r["ramp_vph"])
                if r["base_breakdown"]:
                    ax.add_patch(
                        Rectangle(
                            (x - step_m / 2, y - step_r / 2),
                            step_m,
                            step_r,
                            fill=False,
                            hatch="////",
                            edgecolor="0.35",
                            lw=0.0,
                            zorder=3,
                        )
                    )
                if not r["plan_feasible"]:
                    ax.plot(x, y - step_r * 0.3, "kx", ms=3, mew=0.6, zorder=4)
                flags = "".join(m for m in str(r.get("marks", "")) if m in "fq")  # storage binds; a backlog
                if flags:
                    ax.text(x + step_m * 0.42, y + step_r * 0.42, flags, ha="right", va="top", fontsize=4,
                            zorder=4)  # fmt: skip
                if r["comc_stalls"]:  # no benefit to colour: the ramp is not served
                    ax.text(x, y, "stall", ha="center", va="center", fontsize=5, color="0.3", zorder=4)
                    continue
                grid[i, j] = r["change_overall_delay_pct"]
                ax.text(
                    x,
                    y,
                    f"{r['change_overall_delay_pct']:+.0f}",
                    ha="center",
                    va="center",
                    fontsize=5,
                    zorder=4,
                )
            mesh = ax.pcolormesh(edges_m, edges_r, grid, cmap="RdBu_r", norm=norm, zorder=1)
            if curve is not None:
                ax.plot(curve[0], curve[1], "k-", lw=1.2, label=curve_label, zorder=5)
            ax.set_xlim(edges_m[0], edges_m[-1])
            ax.set_ylim(edges_r[0], edges_r[-1])
            ax.set_title(f"{panel}")
            ax.set_xlabel("mainline flow (veh/h)")
            ax.set_ylabel("ramp flow (veh/h)")
            ax.grid(False)
        if curve is not None:
            axes[0][0].legend(loc="upper right", fontsize=6)
        fig.subplots_adjust(wspace=0.35)
        if mesh is not None:
            bar = fig.colorbar(mesh, ax=axes[0].tolist(), shrink=0.9)
            bar.set_label("overall delay, CoMC vs base (%)")
        fig.text(
            0.01, -0.02,
            f"hatched: base breaks down (mean mainline speed < {v_crit_kmh:g} km/h); "
            "x: no feasible plan, or one the corridor cannot hold (CoMC runs as base); "
            "stall: CoMC serves under half of the ramp demand (grey, not a benefit);\n"
            "f: the ramp's storage (constraint f) binds or leaves no plan; "
            f"q: CoMC leaves {backlog_share:.0%} or more of the ramp demand waiting to enter",
            fontsize=6,
        )  # fmt: skip
        fig.savefig(out)
        plt.close(fig)
    return out
