"""A CoMC control plan: the planner's decision (n, v_C, d) and everything derived from it, in SI units.

Fields carry their units, as :meth:`Plan.as_json` spells them; :mod:`comc_sim.planner.model` makes plans.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from comc_sim.planner.inputs import mps_to_kmh

Variant = Literal["tabulated", "printed"]
VARIANTS: tuple[Variant, ...] = ("tabulated", "printed")
"""The two readings of gap constraint a."""

STORAGE_BINDING = "f: ramp storage"
"""Constraint f, the ramp's storage, among a plan's :attr:`Plan.binding` constraints."""


@dataclass(frozen=True)
class Plan:
    """A CoMC control plan and everything needed to execute and check it (SI units)."""

    feasible: bool
    reason: str
    variant: Variant
    main_vph: float
    ramp_vph: float
    n: int = 0
    v_c_mps: float = math.nan
    d_m: float = math.nan
    h_c_s: float = math.nan
    q_c_vph: float = math.nan
    k_c_vpkm: float = math.nan
    h_o_s: float = math.nan
    omega_mps: float = math.nan
    m: int = 0
    m_relaxed: float = math.nan
    t_sw_s: float = math.nan
    cycle_s: float = math.nan
    cycles_per_hour: float = math.nan
    t_acc_s: float = math.nan
    a_mps2: float = math.nan
    wait_position_m: float = math.nan
    braking_distance_m: float = math.nan
    queue_places: float = math.nan
    """Standstill places (L + CC0) between WP and S_BR from the ramp's entry; constraint f keeps
    it >= 2 n (infinite without a ramp length; None in :meth:`as_json`)."""
    g_create_s: float = math.nan
    g_require_s: float = math.nan
    sum_main_delay_veh_s: float = math.nan
    sum_ramp_delay_veh_s: float = math.nan
    delay_veh_s_per_h: float = math.nan
    delay_exact_m_veh_s_per_h: float = math.nan
    binding: tuple[str, ...] = ()

    def as_json(self) -> dict[str, object]:
        """The plan as JSON-ready data, with km/h and the keys the CLI promises."""
        out: dict[str, object] = {
            "feasible": self.feasible,
            "reason": self.reason,
            "variant": self.variant,
            "main_vph": self.main_vph,
            "ramp_vph": self.ramp_vph,
        }
        if not self.feasible:
            return out
        out.update(
            n=self.n,
            v_c_kmh=mps_to_kmh(self.v_c_mps),
            v_c_mps=self.v_c_mps,
            d_m=self.d_m,
            h_c_s=self.h_c_s,
            q_c_vph=self.q_c_vph,
            k_c_vpkm=self.k_c_vpkm,
            h_o_s=self.h_o_s,
            omega_mps=self.omega_mps,
            omega_kmh=mps_to_kmh(self.omega_mps),
            m=self.m,
            m_relaxed=self.m_relaxed,
            t_sw_s=self.t_sw_s,
            cycle_s=self.cycle_s,
            cycles_per_hour=self.cycles_per_hour,
            t_acc_s=self.t_acc_s,
            a_mps2=self.a_mps2,
            wait_position_m=self.wait_position_m,
            braking_distance_m=self.braking_distance_m,
            queue_places=self.queue_places if math.isfinite(self.queue_places) else None,
            g_create_s=self.g_create_s,
            g_require_s=self.g_require_s,
            sum_main_delay_veh_s=self.sum_main_delay_veh_s,
            sum_ramp_delay_veh_s=self.sum_ramp_delay_veh_s,
            delay_veh_s_per_h=self.delay_veh_s_per_h,
            delay_exact_m_veh_s_per_h=self.delay_exact_m_veh_s_per_h,
            binding=list(self.binding),
        )
        return out
