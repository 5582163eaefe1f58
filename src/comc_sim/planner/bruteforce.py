"""An independent brute-force solver of the planner's problem (checks :func:`.model.solve`)."""

from __future__ import annotations

import numpy as np

from comc_sim.planner.model import Model, infeasible_plan, make_plan, why_infeasible
from comc_sim.planner.plan import Plan

BRUTE_SPEED_STEP_MPS = 0.002
"""Speed grid of the brute-force solver (m/s; 0.0072 km/h)."""


def solve_bruteforce(model: Model, speed_step_mps: float = BRUTE_SPEED_STEP_MPS) -> Plan:
    """Independent global search: a fine grid over v_C, every n, and the exact best d for each.

    It shares only the delay sums (27) with :func:`solve`: the bounds on d come from evaluating the
    constraint definitions (8), (16), (23)-(24) directly, and the best d from a parabola through
    three values of the objective, so it checks the breakpoint reasoning and eqs. (28)-(30).
    """
    v_lo, v_hi = model.speed_range()
    v = np.arange(v_lo, v_hi, speed_step_mps)[None, :]
    n = model.n_range()
    with np.errstate(divide="ignore", invalid="ignore"):
        # G_create(d) and T_sw(d) are affine in d: locate their limits from two evaluations each.
        g0 = model.g_create(0.0, v)
        d_gap = (model.g_require(n, v) - g0) / (model.g_create(1.0, v) - g0)
        d_acc = v * (v / model.params.a_max + n * model.h_c(v))  # a(d) = v / (d / v - n h_C) = a_max
        t0 = model.t_sw(0.0, v)
        d_sw = (n / model.lam - t0) / (model.t_sw(1.0, v) - t0)
        lo = np.maximum(np.maximum(d_gap, d_acc), 0.0)
        hi = np.where(model.omega(v) > 0, d_sw, -np.inf)
        feasible = lo <= hi
        lo, hi = np.where(feasible, lo, 0.0), np.where(feasible, hi, 1.0)
        mid = 0.5 * (lo + hi)
        y0, y1, y2 = (model.objective(n, x, v) for x in (lo, mid, hi))
        curvature = y0 - 2 * y1 + y2
        vertex = mid - 0.5 * (hi - lo) * (y2 - y0) / (2 * curvature)
        d = np.where(curvature > 0, np.clip(vertex, lo, hi), np.where(y0 <= y2, lo, hi))
        value = np.where(feasible, model.objective(n, d, v), np.inf)
    if not np.any(np.isfinite(value)):
        return infeasible_plan(model, why_infeasible(model))
    i, j = np.unravel_index(int(np.argmin(value)), value.shape)
    return make_plan(model, int(n[i, 0]), float(d[i, j]), float(v[0, j]))
