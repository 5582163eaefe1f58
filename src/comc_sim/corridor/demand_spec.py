"""The ``[demand]`` table of a scenario: both streams' flows, their profiles, CAV share and entry lanes."""

from __future__ import annotations

from dataclasses import dataclass, field

from comc_sim.config import ConfigError
from comc_sim.corridor.demand_profile import Profile, check_profile
from comc_sim.corridor.network import MAX_MAIN_LANES

MAX_LANE_VPH = 5000.0
"""Largest mainline demand a lane may be given (veh/h), above any lane's capacity."""


@dataclass(frozen=True)
class DemandSpec:
    """Poisson demand (exponential headways) of the two streams."""

    main_vph: float = field(metadata={"range": (0.0, MAX_LANE_VPH * MAX_MAIN_LANES), "unit": "veh/h"})
    """All lanes together; at most :data:`MAX_LANE_VPH` a lane (checked with ``[network] main_lanes``)."""
    ramp_vph: float = field(metadata={"range": (0.0, 5000.0), "unit": "veh/h"})
    depart_speed: str = "desired"
    """SUMO departSpeed: "desired" inserts at the design speed only when that is safe (else it waits)."""
    cav_share: float = field(default=1.0, metadata={"range": (0.0, 1.0), "unit": ""})
    """Share of CAVs in both streams; the others are human-driven (``[hdv]``), drawn per vehicle."""
    main_profile: Profile = ()
    """Time-varying mainline demand, ``[[start_s, flow_vph], ...]`` (:mod:`comc_sim.corridor.demand_profile`);
    empty: constant ``main_vph``, which stays the nominal demand a fixed plan is made for."""
    ramp_profile: Profile = ()
    """Time-varying ramp demand, as ``main_profile``."""
    main_lane_shares: tuple[float, ...] = ()
    """Share of the mainline demand entering on each lane, merge lane first (one per ``[network]
    main_lanes``); empty: equal shares. Each vehicle's lane is drawn with these odds, so every lane's
    arrivals stay Poisson (a thinned Poisson stream is one)."""

    def validate(self) -> None:
        """Known departSpeed keywords only; well-formed profiles and lane shares."""
        check_profile("main_profile", self.main_profile)
        check_profile("ramp_profile", self.ramp_profile)
        allowed = ("desired", "max", "avg", "speedLimit", "last", "random")
        if self.depart_speed not in allowed:
            raise ConfigError(f"depart_speed = {self.depart_speed!r}; allowed {', '.join(allowed)}")
        check_lane_shares("main_lane_shares", self.main_lane_shares)

    def lane_shares(self, main_lanes: int) -> tuple[float, ...]:
        """The share of the mainline demand on each of ``main_lanes`` lanes (adding up to 1 exactly)."""
        shares = self.main_lane_shares or (1.0,) * main_lanes
        return tuple(share / sum(shares) for share in shares)


def check_lane_shares(key: str, shares: tuple[float, ...]) -> None:
    """Lane shares (empty, or each in [0, 1] adding up to 1), else an error naming ``key``."""
    if any(not 0.0 <= share <= 1.0 for share in shares):
        raise ConfigError(f"{key} = {list(shares)}; each allowed [0, 1]")
    if shares and abs(sum(shares) - 1.0) > 1e-6:
        raise ConfigError(f"{key} = {list(shares)} add up to {sum(shares):g}; allowed: shares adding up to 1")
