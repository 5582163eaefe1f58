"""Planner figures: Fig. 5 (D_opt | v_C against v_C) and Fig. 6 (maximum ramp flow CoMC serves)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from comc_sim.planner.curves import max_ramp_flow, vc_curve
from comc_sim.planner.inputs import KMH_PER_MPS, SECONDS_PER_HOUR, PlannerParams, Table4Row, mps_to_kmh
from comc_sim.planner.model import VARIANTS, Model, Variant, solve

PAPER_RC: Any = {
    "font.family": "serif",
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "savefig.dpi": 200,
    "savefig.bbox": "tight",
}
"""Matplotlib settings for single-column journal figures."""

VARIANT_STYLE = {"tabulated": ("C0", "-"), "printed": ("C3", "--")}
"""Colour and line style of each gap-constraint reading."""


def plot_vc_curve(
    params: PlannerParams, main_vph: float, ramp_vph: float, out: Path, variant: Variant = "tabulated"
) -> Path:
    """Fig. 5: D_opt | v_C against v_C, breakpoints visible as jumps, the optimum marked."""
    model = Model(params, main_vph / SECONDS_PER_HOUR, ramp_vph / SECONDS_PER_HOUR, variant)
    v_lo, v_hi = model.speed_range()
    speeds = np.linspace(v_lo, v_hi, 4000)
    values, ns = vc_curve(model, speeds)
    plan = solve(model)
    with plt.rc_context(PAPER_RC):
        fig, ax = plt.subplots(figsize=(3.5, 2.6))
        finite = np.isfinite(values)
        best = float(np.min(values[finite])) if finite.any() else 1.0
        shown = finite & (values <= 2.0 * best)
        # Break the line at every change of n so the jumps at the breakpoints are not drawn as slopes.
        segments = np.split(np.arange(len(speeds)), np.flatnonzero(np.diff(ns) != 0) + 1)
        for seg in segments:
            seg = seg[shown[seg]]
            if len(seg) < 2:
                continue
            ax.plot(speeds[seg] * KMH_PER_MPS, values[seg] / 1000.0, color="k", lw=1.0)
            if mps_to_kmh(float(speeds[seg[-1]] - speeds[seg[0]])) >= 2.0:
                ax.annotate(
                    f"n={ns[seg[0]]}",
                    (mps_to_kmh(float(speeds[seg[0]])), values[seg[0]] / 1000.0),
                    textcoords="offset points",
                    xytext=(2, 4),
                    fontsize=6,
                    color="0.35",
                )
        if plan.feasible:
            ax.plot(
                mps_to_kmh(plan.v_c_mps), plan.delay_veh_s_per_h / 1000.0, "o", color="red", ms=5, zorder=5
            )
            ax.text(
                0.03,
                0.95,
                f"optimum (red): n = {plan.n}\n$v_C$ = {mps_to_kmh(plan.v_c_mps):.2f} km/h\n"
                f"d = {plan.d_m:.0f} m",
                transform=ax.transAxes,
                ha="left",
                va="top",
                fontsize=7,
                color="red",
            )
        if shown.any():
            ax.set_xlim(mps_to_kmh(v_lo), mps_to_kmh(float(speeds[shown][-1])) + 1.0)
        ax.set_xlabel("$v_C$ (km/h)")
        ax.set_ylabel(r"$D_{opt}|v_C$ ($10^3$ veh$\cdot$s/h)")
        ax.set_title(f"$q_{{main}}$ = {main_vph:.0f} veh/h, $q_{{ramp}}$ = {ramp_vph:.0f} veh/h ({variant})")
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out)
        plt.close(fig)
    return out


def plot_capacity(
    params: PlannerParams,
    out: Path,
    scenarios: Sequence[Table4Row] = (),
    main_range_vph: tuple[float, float] = (200.0, 3000.0),
    variants: Sequence[Variant] = VARIANTS,
) -> Path:
    """Fig. 6: the largest ramp flow with a feasible CoMC plan, against mainline flow."""
    mains = np.arange(main_range_vph[0], main_range_vph[1] + 1.0, 50.0)
    with plt.rc_context(PAPER_RC):
        fig, ax = plt.subplots(figsize=(3.5, 2.6))
        for variant in variants:
            colour, style = VARIANT_STYLE[variant]
            limits = [max_ramp_flow(params, float(q), variant) for q in mains]
            ax.plot(mains, limits, style, color=colour, lw=1.2, label=f"{variant}")
        for row in scenarios:
            ax.plot(row.demand.main_vph, row.demand.ramp_vph, "k^", ms=4)
            ax.annotate(
                row.name,
                (row.demand.main_vph, row.demand.ramp_vph),
                textcoords="offset points",
                xytext=(3, 3),
                fontsize=6,
            )
        ax.set_xlabel("mainline flow (veh/h)")
        ax.set_ylabel("maximum ramp flow (veh/h)")
        ax.set_title(
            f"$v_O$={mps_to_kmh(params.v_o):.0f} km/h, $v_{{crit}}$={mps_to_kmh(params.v_crit):.0f} km/h, "
            f"n$\\leq${params.max_platoon_size}"
        )
        ax.set_xlim(0, main_range_vph[1])
        ax.set_ylim(bottom=0)
        ax.legend(title="gap constraint", loc="upper right", frameon=False)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out)
        plt.close(fig)
    return out
