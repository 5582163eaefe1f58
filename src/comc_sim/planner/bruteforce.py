"""Independent brute-force solvers of the planner's problems, to check the fast ones.

:func:`solve_bruteforce` checks :func:`.model.solve` (one lane); :func:`plan_lanes_bruteforce`
checks :func:`.multilane.plan_lanes` (the courtesy flow on N lanes).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from comc_sim.planner.inputs import SECONDS_PER_HOUR, PlannerParams
from comc_sim.planner.model import Model, infeasible_plan, make_plan, why_infeasible
from comc_sim.planner.multilane import DEFAULT_COURTESY, CourtesySpec, LanePlan, lane_problem
from comc_sim.planner.plan import Plan, Variant

BRUTE_SPEED_STEP_MPS = 0.002
"""Speed grid of the brute-force solver (m/s; 0.0072 km/h)."""


def solve_bruteforce(model: Model, speed_step_mps: float = BRUTE_SPEED_STEP_MPS) -> Plan:
    """Independent global search: a fine grid over v_C, every n, and the exact best d for each.

    It shares only the delay sums (27) and constraint f's queue length with :func:`solve`: the
    bounds on d come from evaluating the constraint definitions (8), (16), (23)-(24) and WP's (17)
    directly, and the best d from a parabola through three values of the objective, so it checks
    the breakpoint reasoning and eqs. (28)-(30).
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
        if model.params.ramp_m is not None:  # constraint f: WP(d) = v t_ACC(d) / 2 (eqs. 15, 17), affine
            wp0, wp1 = (v * (x / v - n * model.h_c(v)) / 2 for x in (0.0, 1.0))
            hi = np.minimum(hi, (model.params.ramp_m - model.queue_room_m(n) - wp0) / (wp1 - wp0))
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


BRUTE_COURTESY_STEP_VPH = 2.0
"""Courtesy-flow grid of the multi-lane brute force (veh/h)."""

BRUTE_COURTESY_VERIFIED = 3
"""Best grid points of the multi-lane brute force re-solved with :func:`solve_bruteforce`."""


def plan_lanes_bruteforce(
    params: PlannerParams,
    lane_flows_vph: Sequence[float],
    ramp_vph: float,
    variant: Variant = "tabulated",
    courtesy: CourtesySpec | None = DEFAULT_COURTESY,
    step_vph: float = BRUTE_COURTESY_STEP_VPH,
) -> LanePlan:
    """Check of :func:`.multilane.plan_lanes`: every courtesy flow on a fine grid, no search.

    D(c) is evaluated with :func:`.model.solve` at every ``step_vph`` from 0 to c_max (both included); the
    few best grid points are solved again with :func:`solve_bruteforce`, which is independent of the
    breakpoint method, and the best of those is returned, so the merge-lane plan is the brute force's.
    """
    problem = lane_problem(params, lane_flows_vph, ramp_vph, variant, courtesy)
    grid = np.append(np.arange(0.0, problem.c_max, step_vph / SECONDS_PER_HOUR), problem.c_max)
    values = np.array([problem.objective(float(c))[0] for c in grid])
    if not np.any(np.isfinite(values)):
        return problem.infeasible()
    candidates = []
    for i in np.argsort(values)[:BRUTE_COURTESY_VERIFIED]:
        c = float(grid[i])
        plan = solve_bruteforce(problem.model(c))
        if plan.feasible:
            candidates.append((plan.delay_veh_s_per_h + problem.courtesy_delay(c), c, plan))
    if not candidates:
        return problem.infeasible()
    _value, c, plan = min(candidates, key=lambda item: item[0])
    return problem.result(c, plan)
