"""Calibration figures (``comc calibrate``): the convergence of the study and its Pareto front."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

from comc_sim.plots.planner import PAPER_RC

STREAMS = (("ramp", "C0", "ramp"), ("mainline", "C3", "mainline"))
"""Objective column, colour, label."""


def plot_convergence(
    trials: pd.DataFrame, noise: pd.DataFrame, seeds: int, out: Path, title: str = ""
) -> Path:
    """The study's convergence, with the seed study's noise when it ran.

    Left: the objectives' seed noise against seeds per trial, the chosen number marked. Right: every
    trial's worse objective and the feasible running best.
    """
    with plt.rc_context(PAPER_RC):
        panels = 2 if not noise.empty else 1
        fig, axes = plt.subplots(1, panels, figsize=(3.9 * panels, 3.0), squeeze=False)
        if not noise.empty:
            ax = axes[0, 0]
            spread = noise.dropna(subset=["sd"])
            for objective, colour, label in STREAMS:
                part = spread[spread["objective"] == objective]
                for i, (_, prof) in enumerate(part.groupby("profile")):
                    ax.plot(prof["seeds"], prof["sd"], "-", color=colour, lw=0.9, alpha=0.7,
                            label=label if i == 0 else None)  # fmt: skip
                # how far apart the profiles are, over all their seeds: noise must sit well below it
                full = noise.dropna(subset=["all"])
                between = full[full["objective"] == objective]["all"].std(ddof=1)
                ax.axhline(between, color=colour, ls=":", lw=0.9)
            ax.axvline(seeds, color="0.3", ls="--", lw=0.8)
            ax.set_yscale("log")
            ax.set_xlabel("seeds per trial")
            ax.set_ylabel("objective's SD over seed draws")
            ax.set_title("seed noise (dotted: SD between profiles)", fontsize="small")
            ax.legend(fontsize="x-small")
        ax = axes[0, panels - 1]
        feasible = trials[trials["feasible"]]
        ax.semilogy(trials["trial"], trials["minmax"], "o", color="0.75", ms=2.5, label="trial")
        ax.semilogy(feasible["trial"], feasible["minmax"], "o", color="0.35", ms=2.5, label="feasible trial")
        ax.semilogy(trials["trial"], trials["best_minmax_so_far"], "-", color="C2", lw=1.2,
                    label="best feasible so far")  # fmt: skip
        ax.set_xlabel("trial")
        ax.set_ylabel("max(ramp, mainline) objective")
        ax.legend(fontsize="x-small")
        if title:
            fig.suptitle(title, fontsize="small")
        fig.tight_layout()
        fig.savefig(out)
        plt.close(fig)
    return out


def plot_front(trials: pd.DataFrame, chosen: int, out: Path, title: str = "") -> Path:
    """Ramp-delay objective against mainline-delay objective: every trial, the feasible front, the choice."""
    with plt.rc_context(PAPER_RC):
        fig, ax = plt.subplots(figsize=(3.8, 3.2))
        trials = trials[trials["ramp"] < 1e5]  # a trial with a failed run has no objectives to draw
        infeasible = trials[~trials["feasible"]]
        feasible = trials[trials["feasible"]]
        front = feasible[feasible["pareto"]].sort_values("ramp")
        ax.loglog(
            infeasible["ramp"], infeasible["mainline"], "x", color="0.7", ms=3.5, label="infeasible (unsafe)"
        )
        ax.loglog(feasible["ramp"], feasible["mainline"], "o", color="0.55", ms=3, label="feasible")
        ax.loglog(front["ramp"], front["mainline"], "-o", color="C0", ms=3.5, lw=1, label="Pareto front")
        pick = trials[trials["trial"] == chosen]
        ax.loglog(pick["ramp"], pick["mainline"], "*", color="C3", ms=11, label=f"chosen (#{chosen})")
        low = min(trials["ramp"].min(), trials["mainline"].min())
        high = max(trials["ramp"].max(), trials["mainline"].max())
        ax.plot([low, high], [low, high], ":", color="0.5", lw=0.8, label="equal errors")
        ax.set_xlabel("ramp-delay error (mean sq. log ratio)")
        ax.set_ylabel("mainline error (mean sq. log ratio + 2C q)")
        ax.legend(fontsize="x-small")
        if title:
            ax.set_title(title, fontsize="small")
        fig.savefig(out)
        plt.close(fig)
    return out
