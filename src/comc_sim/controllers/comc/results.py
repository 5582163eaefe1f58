"""The controller's outputs: the ``cycles`` table (plan against execution) and its ``summary.json`` keys.

The package's only pandas import.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from comc_sim.controllers.comc.delays import PARTS, parts_s
from comc_sim.controllers.comc.state import Counters, Cycle, CyclePhase
from comc_sim.controllers.comc.trips import TripLog
from comc_sim.controllers.names import PAPER_COMC
from comc_sim.planner.inputs import mps_to_kmh
from comc_sim.planner.model import Plan


def mean_or_nan(values: list[float]) -> float:
    """Mean of the finite values, NaN if there are none (a cycle still under way)."""
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


TRIP_COLUMNS = (
    "registered_s", "entry_s", "stood_s", "stood_x_m", "formed_s", "cycle", "release_s", "x0_m",
    "mp_s", "merge_s", "merge_x_m", "late", "exit_s",
)  # fmt: skip
"""Timestamps and places of the ``ramp_delays`` table (:class:`delays.RampTrip`)."""


def ramp_delays_table(trips: TripLog) -> pd.DataFrame:
    """One row per ramp vehicle: its timestamps, the six parts of its delay and their sum (s)."""
    rows = []
    for trip in trips.trips.values():
        parts = parts_s(trip, trips.ideal_s, trips.entry_x_m, trips.exit_x_m)
        row: dict[str, object] = {"veh": trip.veh, **{c: getattr(trip, c) for c in TRIP_COLUMNS}}
        row.update({f"{name}_delay_s": parts[name] for name in PARTS})
        row["delay_s"] = sum(parts.values())  # NaN unless the vehicle has left the section
        rows.append(row)
    columns = ["veh", *TRIP_COLUMNS, *(f"{name}_delay_s" for name in PARTS), "delay_s"]
    return pd.DataFrame(rows, columns=columns)


def cycles_table(plan: Plan, cycles: list[Cycle], delays: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per merging cycle: the plan, F, the platoon, how it arrived and merged.

    With ``delays`` (the ``ramp_delays`` table), also the mean parts of its members' delays.
    """
    by_cycle = (
        delays[delays["cycle"] >= 0].groupby("cycle")[[f"{name}_delay_s" for name in PARTS]].mean()
        if delays is not None and not delays.empty
        else pd.DataFrame()
    )
    rows = []
    for c in cycles:
        members = [m for m in c.members if not m.self_driving]  # the steered ones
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
                "platoon_size": len(c.members),
                "late_merge_gap": c.late_merge_gap,
                "self_driving_members": len(c.members) - len(members),
                "waiting_at_appointment": c.waiting_at_appointment,
                "appointed_s": c.appointed_s,
                "facilitator": c.facilitator,
                "declined": ",".join(c.declined),
                "members": ",".join(m.veh for m in c.members),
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
                "anticipated": c.anticipated,
                "predicted_formed_s": c.predicted_formed_s,
                "predicted_sc_s": c.predicted_sc_s,
                "expected_size": c.expected_size,
                "standing_at_sc": c.standing_at_sc,
                **{f"mean_{p}_delay_s": _cycle_mean(by_cycle, f"{p}_delay_s", c.index) for p in PARTS},
            }
        )
    return pd.DataFrame(rows)


def _cycle_mean(by_cycle: pd.DataFrame, column: str, cycle: int) -> float:
    """A cycle's mean of ``column`` from the per-cycle means, NaN if it released nobody."""
    if by_cycle.empty or cycle not in by_cycle.index:
        return math.nan
    return float(by_cycle[column].loc[cycle])


def summary(
    plan: Plan,
    cycles: list[Cycle],
    counters: Counters,
    queue_length: int,
    active: bool,
    inactive_reason: str,
    delays: pd.DataFrame,
    model: dict[str, float],
    shockwave_gap: str,
    controller: str = PAPER_COMC,
) -> dict[str, object]:
    """CoMC's keys of ``summary.json`` (:data:`comc_sim.sim.metrics.COMC_KEYS`), as ``controller``.

    ``ramp_delay_<part>_s``: mean parts over the ramp vehicles that left the measured section
    (``ramp_delays``); ``model_ramp_delay_<part>_s``: the model's (:func:`delays.model_parts`).
    """
    released = [c for c in cycles if c.members]
    leaders = [c.members[0] for c in released if math.isfinite(c.members[0].mp_time_s)]
    sizes = [len(c.members) for c in released]
    members = [m for c in released for m in c.members if not m.self_driving]
    return {
        "controller": controller,  # the adaptive controller overrides it with its own name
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
        "humans_released": counters.humans_released,
        "self_driving_members": sum(m.self_driving for c in released for m in c.members),
        "shockwave_gap": shockwave_gap,
        "anticipated_cycles": sum(c.anticipated for c in cycles),
        "anticipation_fallbacks": counters.anticipation_fallbacks,
        "anticipation_short": counters.anticipation_short,
        "late_merge_call_offs": counters.late_merge_call_offs,
        "late_merge_gaps": counters.late_merge_gaps,
        "vehicles_lost": counters.vehicles_lost,
        "queue_overflow": counters.queue_overflow,
        "max_merge_x_m": max((m.merge_x_m for m in members if math.isfinite(m.merge_x_m)), default=math.nan),
        **split_summary(delays, model),
    }


def split_summary(delays: pd.DataFrame, model: dict[str, float]) -> dict[str, float | int]:
    """Mean parts of the measured ramp delay beside the model's (s)."""
    done = delays[delays["delay_s"].notna()] if not delays.empty else delays
    out: dict[str, float | int] = {"ramp_delay_split_vehicles": len(done)}
    for name in PARTS:
        out[f"ramp_delay_{name}_s"] = float(done[f"{name}_delay_s"].mean()) if len(done) else math.nan
    out["ramp_delay_parts_sum_s"] = float(done["delay_s"].mean()) if len(done) else math.nan
    for name in PARTS:
        out[f"model_ramp_delay_{name}_s"] = model[name]
    out["model_ramp_delay_s"] = float(sum(model.values()))
    return out
