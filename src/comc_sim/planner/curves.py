"""The planner's curves for the figures: D_opt | v_C (Fig. 5) and the largest ramp flow served (Fig. 6)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from comc_sim.planner.inputs import PlannerParams
from comc_sim.planner.model import FloatArray, Model, plan_for
from comc_sim.planner.plan import Variant


def vc_curve(model: Model, speeds: FloatArray) -> tuple[FloatArray, NDArray[np.int64]]:
    """D_opt | v_C and n_opt | v_C over ``speeds`` (Fig. 5); inf and 0 where infeasible."""
    n_best, d_best = model.best_over_n(speeds)
    return d_best, n_best


def max_ramp_flow(
    params: PlannerParams, main_vph: float, variant: Variant = "tabulated", tol_vph: float = 0.5
) -> float:
    """Largest ramp flow (veh/h) for which a feasible plan exists at ``main_vph`` (Fig. 6)."""
    lo, hi = 1.0, 4000.0
    if not plan_for(params, main_vph, lo, variant).feasible:
        return 0.0
    while hi - lo > tol_vph:
        mid = 0.5 * (lo + hi)
        if plan_for(params, main_vph, mid, variant).feasible:
            lo = mid
        else:
            hi = mid
    return lo
