"""The penetration figure: delay against the CAV share, base, ALINEA and CoMC, a row per demand."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

from comc_sim.controllers.names import PAPER_COMC
from comc_sim.plots.planner import PAPER_RC

CONTROLLER_STYLE = {
    "base": ("0.2", "o", "base"),
    "alinea": ("C1", "s", "ALINEA"),
    PAPER_COMC: ("C0", "^", "CoMC"),
}
"""Colour, marker and label per controller."""

PANELS = (("mainline_delay_s", "mainline"), ("ramp_delay_s", "ramp"), ("overall_delay_s", "overall"))
"""The delays drawn, one column each."""


def plot_penetration(table: pd.DataFrame, out: Path) -> Path:
    """Mean delay (95 % CI bars) against the CAV share (``experiments.penetration.penetration_table``)."""
    demands = sorted(table["demand"].unique())
    with plt.rc_context(PAPER_RC):
        fig, axes = plt.subplots(
            len(demands), len(PANELS), figsize=(7.2, 2.2 * len(demands) + 0.5), sharex=True, squeeze=False
        )
        for row, demand in enumerate(demands):
            part = table[table["demand"] == demand]
            for col, (measure, label) in enumerate(PANELS):
                ax = axes[row][col]
                for controller, (colour, marker, name) in CONTROLLER_STYLE.items():
                    rows = part[part["controller"] == controller].sort_values("cav_share")
                    if rows.empty:
                        continue
                    ax.errorbar(
                        100 * rows["cav_share"], rows[measure], yerr=rows[f"{measure}_ci95"].fillna(0.0),
                        color=colour, marker=marker, ms=4, lw=1.2, capsize=2, label=name,
                    )  # fmt: skip
                ax.set_title(f"{demand}: {label} delay (s)", loc="left")
                ax.set_ylim(bottom=0)
        for ax in axes[-1]:
            ax.set_xlabel("CAV share (%)")
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="upper center", ncol=3, frameon=False, bbox_to_anchor=(0.5, 1.02))
        fig.tight_layout(rect=(0, 0, 1, 0.96))
        fig.savefig(out)
        plt.close(fig)
    return out
