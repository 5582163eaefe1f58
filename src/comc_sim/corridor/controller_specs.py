"""Settings of controllers other than CoMC's own ``[comc]`` table.

ALINEA's ``[alinea]`` and the per-vehicle merging strategies' ``[fifo_optimal]`` and
``[virtual_platoon]`` (docs/strategies.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from comc_sim.config import ConfigError
from comc_sim.corridor.network import CorridorGeometry

ZONE_CLEARANCE_M = 50.0
"""A per-vehicle strategy's zones end this far from a road's ends (m): vehicles are inserted at a
road's start and need room to be registered before their zone."""

MIN_STORAGE_M = 10.0
"""Shortest queue storage the meter accepts (m): one queue place (L + CC0 + 2 m = 7.9 m) and the
gap to the stop line."""


@dataclass(frozen=True)
class AlineaSpec:
    """ALINEA local ramp metering (Papageorgiou et al. 1991): its meter, loop and regulator."""

    stop_line_m: float = field(default=150.0, metadata={"range": (0.0, 5000.0), "open": "lo", "unit": "m"})
    """The meter's stop line, upstream of MP (a released vehicle reaches the ramp speed before MP)."""
    detector_x_m: float = field(default=200.0, metadata={"range": (0.0, 5000.0), "unit": "m"})
    """The occupancy loop on the through lane, downstream of MP, where the merge's congestion forms."""
    target_occupancy_pct: float = field(
        default=10.0, metadata={"range": (0.0, 100.0), "open": "lo", "unit": "%"}
    )
    """o*: about the critical occupancy of the measured fundamental diagram at the loop."""
    gain_vph_per_pct: float = field(
        default=70.0, metadata={"range": (0.0, 1000.0), "open": "lo", "unit": "veh/h/%"}
    )
    """K_R of r(k) = r(k-1) + K_R (o* - o(k))."""
    cycle_s: float = field(default=60.0, metadata={"range": (5.0, 600.0), "unit": "s"})
    """Regulator and signal cycle; the loop's occupancy is averaged over one cycle."""
    min_rate_vph: float = field(default=240.0, metadata={"range": (0.0, 5000.0), "unit": "veh/h"})
    max_rate_vph: float = field(
        default=1800.0, metadata={"range": (0.0, 5000.0), "open": "lo", "unit": "veh/h"}
    )
    saturation_vph: float = field(
        default=1800.0, metadata={"range": (0.0, 5000.0), "open": "lo", "unit": "veh/h"}
    )
    """Discharge rate of the stop line at green: green time = cycle * rate / saturation."""
    amber_s: float = field(default=4.0, metadata={"range": (0.0, 60.0), "unit": "s"})
    """Amber after each green: 1 s to react plus v_r / 2b (3 s at 60 km/h, 2.75 m/s^2)."""
    min_green_s: float = field(default=2.0, metadata={"range": (0.0, 60.0), "unit": "s"})
    """Shortest green (one vehicle)."""
    queue_reserve_m: float = field(default=150.0, metadata={"range": (0.0, 5000.0), "unit": "m"})
    """The ramp next to its entry that the queue management keeps free: the storage w_max is the queue
    places from the stop line back to this far from the entry (Smaragdis & Papageorgiou 2003)."""

    def validate(self) -> None:
        """Rate bounds in order, and within the stop line's discharge."""
        if not self.min_rate_vph <= self.max_rate_vph <= self.saturation_vph:
            raise ConfigError(
                f"min_rate_vph = {self.min_rate_vph:g} <= max_rate_vph = {self.max_rate_vph:g} <= "
                f"saturation_vph = {self.saturation_vph:g} must hold"
            )

    def storage_m(self, ramp_m: float) -> float:
        """Ramp the queue may stand on: from the stop line back to ``queue_reserve_m`` from the entry (m)."""
        return ramp_m - self.stop_line_m - self.queue_reserve_m

    def check_storage(self, ramp_m: float, where: str) -> None:
        """The queue must have room for at least one vehicle between the stop line and the reserve."""
        if self.storage_m(ramp_m) < MIN_STORAGE_M:
            raise ConfigError(
                f"{where} [alinea] stop_line_m = {self.stop_line_m:g} m plus queue_reserve_m = "
                f"{self.queue_reserve_m:g} m leave the queue {self.storage_m(ramp_m):g} m of the "
                f"{ramp_m:g} m ramp ([network] ramp_m); allowed stop_line_m + queue_reserve_m <= "
                f"ramp_m - {MIN_STORAGE_M:g} m (room for one queued vehicle)"
            )


@dataclass(frozen=True)
class FifoOptimalSpec:
    """Decentralised optimal merging after Rios-Torres & Malikopoulos (2017): zones and merging speed."""

    control_zone_m: float = field(default=400.0, metadata={"range": (50.0, 5000.0), "unit": "m"})
    """L: the control zone upstream of MP on both roads (the source's 400 m); a vehicle's crossing
    time is assigned where it enters."""
    merge_zone_m: float = field(default=30.0, metadata={"range": (5.0, 1000.0), "unit": "m"})
    """S: the merging zone from MP on the acceleration lane and the through lane (the source's 30 m)."""
    merge_speed_kmh: float = field(
        default=60.0, metadata={"range": (0.0, 200.0), "open": "lo", "unit": "km/h"}
    )
    """v_m: the speed every vehicle crosses the merging zone at. The source has one speed for both
    roads; here the ramp's design speed, the most a ramp vehicle can have at MP."""

    def check_corridor(self, geo: CorridorGeometry) -> None:
        """The zones must lie on the corridor and v_m within the ramp's design speed."""
        upstream_m, ramp_m, acc_lane_m = geo.upstream_m, geo.ramp_m, geo.acc_lane_m
        ramp_speed_kmh = geo.ramp_speed_kmh
        if self.control_zone_m > min(upstream_m, ramp_m) - ZONE_CLEARANCE_M:
            raise ConfigError(
                f"control_zone_m = {self.control_zone_m:g} m does not fit before MP "
                f"([network] upstream_m = {upstream_m:g} m, ramp_m = {ramp_m:g} m); allowed "
                f"control_zone_m <= {min(upstream_m, ramp_m) - ZONE_CLEARANCE_M:g} m"
            )
        if self.merge_zone_m > acc_lane_m - ZONE_CLEARANCE_M:
            raise ConfigError(
                f"merge_zone_m = {self.merge_zone_m:g} m does not fit on the {acc_lane_m:g} m acceleration "
                f"lane; allowed merge_zone_m <= {acc_lane_m - ZONE_CLEARANCE_M:g} m"
            )
        if self.merge_speed_kmh > ramp_speed_kmh:
            raise ConfigError(
                f"merge_speed_kmh = {self.merge_speed_kmh:g} exceeds the ramp's design speed "
                f"([network] ramp_speed_kmh = {ramp_speed_kmh:g}); allowed (0, {ramp_speed_kmh:g}] km/h"
            )


@dataclass(frozen=True)
class VirtualPlatoonSpec:
    """Virtual-vehicle mapping (Uno et al. 1999): where the mapping begins, how fast a gap is closed."""

    range_m: float = field(default=400.0, metadata={"range": (50.0, 5000.0), "unit": "m"})
    """The control point this far upstream of MP on both roads: vehicles are mapped in the order
    they pass it, and ramp vehicles are projected from there on."""
    gap_relax_s: float = field(default=2.0, metadata={"range": (0.1, 60.0), "unit": "s"})
    """A follower closes the error of its gap to a projection in about this time (the speed law's
    time constant)."""

    def check_corridor(self, geo: CorridorGeometry) -> None:
        """The control point must lie on both roads."""
        upstream_m, ramp_m = geo.upstream_m, geo.ramp_m
        if self.range_m > min(upstream_m, ramp_m) - ZONE_CLEARANCE_M:
            raise ConfigError(
                f"range_m = {self.range_m:g} m does not fit before MP ([network] upstream_m = "
                f"{upstream_m:g} m, ramp_m = {ramp_m:g} m); allowed range_m <= "
                f"{min(upstream_m, ramp_m) - ZONE_CLEARANCE_M:g} m"
            )
