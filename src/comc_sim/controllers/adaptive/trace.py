"""The plan trace: one row per re-plan decision, estimates beside the demanded flows and the plan."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from comc_sim.controllers.adaptive.estimator import Estimate
from comc_sim.planner.inputs import mps_to_kmh
from comc_sim.planner.plan import Plan

TRACE_COLUMNS = (
    "t_s", "main_est_vph", "main_se_vph", "ramp_est_vph", "ramp_se_vph", "main_speed_kmh",
    "main_act_vph", "ramp_act_vph", "main_demand_vph", "ramp_demand_vph", "plan_main_vph",
    "plan_ramp_vph", "feasible", "n", "v_c_kmh", "d_m", "running_n", "running_v_c_kmh", "running_d_m",
    "benefit_low_s", "benefit_high_s", "mode", "swap_pending", "queue_veh", "ramp_places",
)  # fmt: skip
"""Columns of ``plan_trace.parquet``: plan-window estimates and their standard errors, the activation
window's, the demanded flows over the plan window, the latest plan (n, v_C, d; from the inputs
``plan_*_vph``), the plan CoMC runs (``running_*``, NaN while inactive), the predicted benefits at the
cautious and generous flows, the mode, CoMC's ramp queue (vehicles) and the places the ramp has for it
under the running plan (NaN before CoMC first ran)."""


@dataclass(frozen=True)
class TraceRow:
    """What the adaptive controller knew and decided at one re-plan decision."""

    t_s: float
    main: Estimate
    ramp: Estimate
    main_act: Estimate
    ramp_act: Estimate
    demand_vph: tuple[float, float]
    inputs_vph: tuple[float, float] | None
    plan: Plan | None
    running: Plan | None
    benefit_low_s: float
    benefit_high_s: float
    mode: str
    swap_pending: bool
    queue_veh: float = math.nan
    ramp_places: float = math.nan


def _plan_cols(plan: Plan | None) -> tuple[float, float, float]:
    if plan is None or not plan.feasible:
        return math.nan, math.nan, math.nan
    return float(plan.n), mps_to_kmh(plan.v_c_mps), plan.d_m


def trace_table(rows: list[TraceRow]) -> pd.DataFrame:
    """The plan trace as a table (:data:`TRACE_COLUMNS`)."""
    records = []
    for r in rows:
        inputs = r.inputs_vph or (math.nan, math.nan)
        records.append(
            (
                r.t_s, r.main.flow_vph, r.main.se_vph, r.ramp.flow_vph, r.ramp.se_vph,
                mps_to_kmh(r.main.speed_mps), r.main_act.flow_vph, r.ramp_act.flow_vph, *r.demand_vph,
                *inputs, bool(r.plan is not None and r.plan.feasible), *_plan_cols(r.plan),
                *_plan_cols(r.running), r.benefit_low_s, r.benefit_high_s, r.mode, r.swap_pending,
                r.queue_veh, r.ramp_places,
            )
        )
    return pd.DataFrame.from_records(records, columns=list(TRACE_COLUMNS))
