"""The strategies side by side: overall delay and fuel per scenario (results/strategies)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from comc_sim.plots.planner import PAPER_RC

STRATEGY_STYLE = {
    "base": ("base", "#bdbdbd", None),
    "alinea": ("ALINEA", "#969696", "////"),
    "fifo-optimal": ("FIFO-optimal", "#fdae6b", None),
    "virtual-platoon": ("virtual platoon", "#e6550d", None),
    "comc-oracle": ("CoMC (paper)", "#3182bd", None),
    "comc": ("adaptive CoMC", "#31a354", None),
}
"""Label, colour and hatch of each strategy's bars."""

PANELS = (
    ("overall_delay_s", "overall delay (s)", True),
    ("overall_fuel_l_per_100km", "fuel (l/100 km)", False),
)
"""What each panel shows: column, axis label, log scale."""


def plot_strategies(table: pd.DataFrame, out: Path) -> Path:
    """Overall delay (log scale, 95 % CI) and fuel per vehicle-km, per scenario and strategy."""
    scenarios = sorted(table["scenario"].unique(), key=lambda s: (s == "peak", s))
    strategies = [s for s in STRATEGY_STYLE if s in set(table["controller"])]
    x = np.arange(len(scenarios))
    width = 0.84 / len(strategies)
    with plt.rc_context(PAPER_RC):
        fig, axes = plt.subplots(len(PANELS), 1, figsize=(7.2, 5.6), sharex=True)
        for ax, (col, label, log) in zip(axes, PANELS, strict=True):
            for k, strategy in enumerate(strategies):
                name, colour, hatch = STRATEGY_STYLE[strategy]
                part = table[table["controller"] == strategy].set_index("scenario").reindex(scenarios)
                err = part.get(f"{col}_ci95")
                ax.bar(
                    x + (k - (len(strategies) - 1) / 2) * width, part[col], width, label=name, color=colour,
                    hatch=hatch, edgecolor="black", linewidth=0.4,
                    yerr=None if err is None else err.fillna(0.0), capsize=1.5, error_kw={"linewidth": 0.6},
                )  # fmt: skip
            ax.set_ylabel(label)
            if log:
                ax.set_yscale("log")
            ax.grid(axis="y", linewidth=0.3, alpha=0.6)
        axes[-1].set_xticks(x, scenarios)
        axes[0].legend(ncol=3, fontsize=7, loc="upper left", frameon=False)
        fig.tight_layout()
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=200)
        plt.close(fig)
    return out
