"""CoMC on more than one lane: the delay changes against base, beside the single-lane result."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from comc_sim.plots.planner import PAPER_RC

VARIANT_STYLE = {
    "comc-oracle-no-courtesy": ("CoMC, no courtesy", "#9ecae1", None),
    "comc-oracle": ("CoMC, courtesy", "#3182bd", None),
    "comc": ("adaptive CoMC", "#31a354", None),
    "comc-warm-start": ("adaptive CoMC, warm start", "#74c476", "xx"),
    "comc-always-on": ("adaptive CoMC, always on", "#a1d99b", "...."),
    "alinea": ("ALINEA", "#bdbdbd", "////"),
}
"""Label, colour and hatch of each variant's bars."""


def plot_multilane_changes(changes: pd.DataFrame, out: Path) -> Path:
    """Change of mainline, ramp and overall delay against base (%), per scenario and variant.

    Black ticks: the single-lane CoMC's change at the same per-lane demand (results/paper).
    """
    scenarios = sorted(changes["scenario"].unique())
    streams = ("mainline", "ramp", "overall")
    variants = [v for v in VARIANT_STYLE if v in set(changes["controller"])]
    x = np.arange(len(scenarios))
    width = 0.8 / len(variants)
    with plt.rc_context(PAPER_RC):
        fig, axes = plt.subplots(len(streams), 1, figsize=(7.2, 7.0), sharex=True)
        for ax, stream in zip(axes, streams, strict=True):
            part = changes[changes["stream"] == stream]
            for k, variant in enumerate(variants):
                label, colour, hatch = VARIANT_STYLE[variant]
                rows = part[part["controller"] == variant].set_index("scenario").reindex(scenarios)
                pos = x - 0.4 + width * (k + 0.5)
                ax.bar(pos, rows["change_pct"], width, color=colour, hatch=hatch, label=label)
                if variant == "comc-oracle":
                    ax.scatter(x, rows["one_lane_change_pct"], marker="_", s=160, color="k", zorder=3, lw=1.5)
            ax.axhline(0, color="k", lw=0.6)
            ax.set_ylabel(f"{stream} delay\nchange (%)")
        axes[-1].set_xticks(x, scenarios)
        handles, labels = axes[0].get_legend_handles_labels()
        one = axes[0].scatter([], [], marker="_", s=160, color="k", lw=1.5)
        fig.tight_layout(rect=(0, 0, 1, 0.94))
        fig.legend(
            [*handles, one], [*labels, "CoMC, one lane, same per-lane demand"], loc="upper center", ncol=4,
            frameon=False, bbox_to_anchor=(0.5, 1.0),
        )  # fmt: skip
        fig.savefig(out)
        plt.close(fig)
    return out
