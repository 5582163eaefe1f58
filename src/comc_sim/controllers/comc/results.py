"""The controller's outputs: the ``cycles`` table (plan against execution) and its ``summary.json`` keys.

The package's only pandas import.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from comc_sim.controllers.comc.state import Counters, Cycle, CyclePhase
from comc_sim.planner import Plan
from comc_sim.planner_inputs import mps_to_kmh


def mean_or_nan(values: list[float]) -> float:
    """Mean of the finite values, NaN if there are none (a cycle still under way)."""
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def cycles_table(plan: Plan, cycles: list[Cycle]) -> pd.DataFrame:
    """One row per merging cycle: the plan, F, the platoon, and how it arrived and merged."""
    rows = []
    for c in cycles:
        members = c.members
        mp_times = [m.mp_time_s for m in members]
        headways = np.diff(mp_times) if len(mp_times) > 1 else np.array([])
        lead = members[0] if members else None
        rows.append(
            {
                "cycle": c.index,
                "phase": c.phase.value,
                "planned_n": plan.n,
                "planned_v_c_kmh": mps_to_kmh(plan.v_c_mps),
                "planned_d_m": plan.d_m,
                "platoon_size": len(members),
                "waiting_at_appointment": c.waiting_at_appointment,
                "appointed_s": c.appointed_s,
                "facilitator": c.facilitator,
                "declined": ",".join(c.declined),
                "members": ",".join(m.veh for m in members),
                "release_s": c.sc_time_s,
                "facilitator_speed_at_sc_kmh": mps_to_kmh(c.sc_speed_mps),
                "facilitator_mp_planned_s": c.f_mp_planned_s,
                "facilitator_mp_s": c.f_mp_time_s,
                "leader_mp_planned_s": lead.mp_target_s if lead else math.nan,
                "leader_mp_s": lead.mp_time_s if lead else math.nan,
                "leader_arrival_error_s": (lead.mp_time_s - lead.mp_target_s) if lead else math.nan,
                "leader_speed_at_mp_kmh": mps_to_kmh(lead.mp_speed_mps) if lead else math.nan,
                "mean_member_speed_at_mp_kmh": mps_to_kmh(mean_or_nan([m.mp_speed_mps for m in members])),
                "planned_h_c_s": plan.h_c_s,
                "headways_at_mp_s": ",".join(f"{h:.3f}" for h in headways),
                "mean_headway_at_mp_s": float(np.mean(headways)) if len(headways) else math.nan,
                "max_headway_error_s": (
                    float(np.max(np.abs(headways - plan.h_c_s))) if len(headways) else math.nan
                ),
                "gap_at_mp_s": c.f_mp_time_s - c.leader_mp_time_s,
                "predicted_gap_at_mp_s": c.predicted_gap_s,
                "g_create_s": plan.g_create_s,
                "merge_positions_m": ",".join(f"{m.merge_x_m:.1f}" for m in members),
                "merge_failures": sum(m.missed_gap for m in members),
                "failed_members": ",".join(m.veh for m in members if m.missed_gap),
                "guarded_members": ",".join(m.veh for m in members if m.guarded),
            }
        )
    return pd.DataFrame(rows)


def summary(
    plan: Plan,
    cycles: list[Cycle],
    counters: Counters,
    queue_length: int,
    active: bool,
    inactive_reason: str,
) -> dict[str, object]:
    """CoMC's keys of ``summary.json`` (:data:`comc_sim.metrics.COMC_KEYS`)."""
    released = [c for c in cycles if c.members]
    leaders = [c.members[0] for c in released if math.isfinite(c.members[0].mp_time_s)]
    sizes = [len(c.members) for c in released]
    members = [m for c in released for m in c.members]
    return {
        "controller": "comc",
        "comc_active": active,
        "comc_inactive_reason": inactive_reason,
        "plan": plan.as_json(),
        "cycles": len(released),
        "cycles_aborted": sum(c.phase is CyclePhase.ABORTED for c in cycles),
        "requests_declined": sum(len(c.declined) for c in cycles),
        "mean_platoon_size": float(np.mean(sizes)) if sizes else math.nan,
        "arrival_error_s": mean_or_nan([abs(m.mp_time_s - m.mp_target_s) for m in leaders]),
        "merge_failures": sum(m.missed_gap for m in members),
        "guard_interventions": counters.guard_interventions,
        "chain_interventions": counters.chain_interventions,
        "holds_refused": counters.holds_refused,
        "ramp_queue_at_end": queue_length,
    }
