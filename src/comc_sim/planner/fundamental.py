"""Fundamental diagrams: equilibrium spacing, headway, flow and density as functions of speed.

The planner only needs speed -> (spacing, headway, flow, density); any diagram with that interface
(for example one fitted to field data) can replace the Wiedemann 99 default of eq. (26).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

Speed = float | NDArray[np.float64]
"""A speed, or an array of speeds: every relation works elementwise."""


class FundamentalDiagram(Protocol):
    """Equilibrium relations of a car-following model, all in SI units."""

    def spacing_m(self, speed_mps: Speed) -> Speed:
        """Front-to-front spacing s at ``speed_mps`` (m)."""
        ...

    def headway_s(self, speed_mps: Speed) -> Speed:
        """Time headway h = s / v (s)."""
        ...

    def flow_vps(self, speed_mps: Speed) -> Speed:
        """Flow q = 1 / h (veh/s)."""
        ...

    def density_vpm(self, speed_mps: Speed) -> Speed:
        """Density k = q / v (veh/m)."""
        ...

    def capacity_vps(self, max_speed_mps: float) -> float:
        """Largest flow the diagram reaches at speeds up to ``max_speed_mps`` (veh/s)."""
        ...


@dataclass(frozen=True)
class W99Diagram:
    """Eq. (26): s = CC0 + L + CC1 * v, h = s / v, q = 1 / h, k = q / v."""

    cc0_m: float
    """Standstill distance CC0 (m)."""
    cc1_s: float
    """Speed-dependent time gap CC1 (s)."""
    length_m: float
    """Vehicle length L (m)."""

    def spacing_m(self, speed_mps: Speed) -> Speed:
        """Eq. (26) desired spacing."""
        return self.cc0_m + self.length_m + self.cc1_s * speed_mps

    def headway_s(self, speed_mps: Speed) -> Speed:
        """Eq. (26) headway."""
        return self.spacing_m(speed_mps) / speed_mps

    def flow_vps(self, speed_mps: Speed) -> Speed:
        """Eq. (26) flow."""
        return speed_mps / self.spacing_m(speed_mps)

    def density_vpm(self, speed_mps: Speed) -> Speed:
        """Eq. (26) density, 1 / s."""
        return 1.0 / self.spacing_m(speed_mps)

    def capacity_vps(self, max_speed_mps: float) -> float:
        """q(v) = v / (CC0 + L + CC1 v) rises with v, so capacity is reached at the top speed."""
        return float(self.flow_vps(max_speed_mps))
