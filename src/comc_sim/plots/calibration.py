"""Calibration figure: the loss of every trial and the best so far (``comc calibrate``)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

from comc_sim.plots.planner import PAPER_RC


def plot_convergence(trials: pd.DataFrame, out: Path, title: str = "") -> Path:
    """Loss per trial (dots, log scale) and the running best (line)."""
    with plt.rc_context(PAPER_RC):
        fig, ax = plt.subplots(figsize=(3.5, 2.6))
        ax.semilogy(trials["trial"], trials["loss"], "o", color="0.5", ms=3, label="trial")
        ax.semilogy(trials["trial"], trials["best_so_far"], "-", color="C3", lw=1.2, label="best so far")
        ax.set_xlabel("trial")
        ax.set_ylabel("loss")
        if title:
            ax.set_title(title)
        ax.legend()
        fig.savefig(out)
        plt.close(fig)
    return out
