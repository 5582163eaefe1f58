"""The driver models' parameters: Wiedemann 99 (CAVs and human drivers) and LC2013 lane changing.

A scenario's ``[w99]``, ``[hdv]`` and ``[lane_change]`` tables, and the keys a driver-behaviour
profile (:mod:`comc_sim.corridor.behaviour`) may override.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from comc_sim.config import ConfigError


@dataclass(frozen=True)
class W99Spec:
    """Wiedemann 99 parameters not in Table III, and the SUMO vType limits around them."""

    cc2_m: float = field(default=8.0, metadata={"range": (0.0, 50.0), "unit": "m"})
    cc3_s: float = field(default=-12.0, metadata={"range": (-100.0, 0.0), "unit": "s"})
    cc4_mps: float = field(default=-0.25, metadata={"range": (-10.0, 0.0), "unit": "m/s"})
    cc5_mps: float = field(default=0.35, metadata={"range": (0.0, 10.0), "unit": "m/s"})
    cc6: float = field(default=6.0, metadata={"range": (0.0, 100.0), "unit": "1e-4 rad/s"})
    cc7_mps2: float = field(default=0.25, metadata={"range": (0.0, 10.0), "unit": "m/s^2"})
    cc8_mps2: float = field(default=2.75, metadata={"range": (0.0, 10.0), "open": "lo", "unit": "m/s^2"})
    cc9_mps2: float = field(default=1.5, metadata={"range": (0.0, 10.0), "open": "lo", "unit": "m/s^2"})
    decel_mps2: float = field(default=4.5, metadata={"range": (0.0, 20.0), "open": "lo", "unit": "m/s^2"})
    emergency_decel_mps2: float = field(
        default=9.0, metadata={"range": (0.0, 20.0), "open": "lo", "unit": "m/s^2"}
    )
    speed_factor: float = field(default=1.0, metadata={"range": (0.1, 3.0), "unit": ""})
    speed_dev: float = field(default=0.0, metadata={"range": (0.0, 1.0), "unit": ""})

    def validate(self) -> None:
        """The emergency deceleration must be at least the ordinary one."""
        if self.emergency_decel_mps2 < self.decel_mps2:
            raise ConfigError(
                f"emergency_decel_mps2 = {self.emergency_decel_mps2} is below decel_mps2 = {self.decel_mps2}"
            )


@dataclass(frozen=True)
class HdvSpec(W99Spec):
    """Human-driven vehicles in mixed traffic: SUMO's own W99 driver (its defaults) with a speed spread.

    The W99 keys of :class:`W99Spec` with SUMO's defaults, plus the two Table III gives the CAVs.
    """

    cc8_mps2: float = field(default=2.0, metadata={"range": (0.0, 10.0), "open": "lo", "unit": "m/s^2"})
    speed_dev: float = field(default=0.1, metadata={"range": (0.0, 1.0), "unit": ""})
    cc0_m: float = field(default=1.5, metadata={"range": (0.0, 10.0), "unit": "m"})
    cc1_s: float = field(default=1.3, metadata={"range": (0.0, 5.0), "open": "lo", "unit": "s"})


@dataclass(frozen=True)
class LaneChangeSpec:
    """LC2013 lane-change parameters (SUMO vType ``lc*`` attributes)."""

    lc_strategic: float = field(default=1.0, metadata={"range": (0.0, 100.0)})
    lc_cooperative: float = field(default=1.0, metadata={"range": (0.0, 1.0)})
    lc_speed_gain: float = field(default=0.0, metadata={"range": (0.0, 100.0)})
    lc_keep_right: float = field(default=0.0, metadata={"range": (0.0, 100.0)})
    lc_assertive: float = field(default=1.0, metadata={"range": (0.0, 100.0), "open": "lo"})
    # Optional LC2013 keys: None leaves SUMO's own default (the attribute is not written).
    lc_cooperative_speed: float | None = field(default=None, metadata={"range": (0.0, 1.0)})
    """lcCooperativeSpeed: how far a through-lane driver adapts its speed to help (SUMO: = lcCooperative)."""
    lc_cooperative_help_time_s: float | None = field(
        default=None, metadata={"range": (0.0, 3600.0), "unit": "s"}
    )
    """lcCooperativeHelpTime: after this wait of a merger, drivers yield to it fully (SUMO: 60 s)."""
    lc_sigma: float | None = field(default=None, metadata={"range": (0.0, 1.0)})
    """lcSigma: lateral imperfection (SUMO: 0)."""
    lc_lookahead_left: float | None = field(default=None, metadata={"range": (0.0, 100.0), "open": "lo"})
    """lcLookaheadLeft: strategic look-ahead of a change to the left against one to the right (SUMO: 2)."""
    lc_cooperative_min_speed: float | None = field(default=None, metadata={"range": (0.0, 1.0)})
    """lcCooperativeMinSpeed: a driver below this share of its lane's speed limit does not help (SUMO: 0)."""
    lc_cooperative_help_threshold_mps: float | None = field(
        default=None, metadata={"range": (0.0, 100.0), "unit": "m/s"}
    )
    """lcCooperativeHelpThreshold: a driver this much faster than the merger's planned speed does not help,
    until the merger has waited lcCooperativeHelpTime (SUMO: -1, always helps)."""
    # The mainline stream's own merger-side keys (None: the value above, both streams). On one lane a
    # mainline vehicle never changes lanes, so these act on the ramp stream only; on more lanes they
    # would also drive every mainline driver's overtaking (a merged ramp vehicle keeps its vType).
    main_lc_assertive: float | None = field(default=None, metadata={"range": (0.0, 100.0), "open": "lo"})
    """lcAssertive of the mainline stream only (None: ``lc_assertive``)."""
    main_lc_strategic: float | None = field(default=None, metadata={"range": (0.0, 100.0)})
    """lcStrategic of the mainline stream only (None: ``lc_strategic``)."""
    main_lc_lookahead_left: float | None = field(default=None, metadata={"range": (0.0, 100.0), "open": "lo"})
    """lcLookaheadLeft of the mainline stream only (None: ``lc_lookahead_left``)."""

    def for_stream(self, stream: str) -> LaneChangeSpec:
        """The keys a vType of ``stream`` gets: the mainline's own merger-side keys where set."""
        if stream != "main":
            return self
        own = {
            "lc_assertive": self.main_lc_assertive,
            "lc_strategic": self.main_lc_strategic,
            "lc_lookahead_left": self.main_lc_lookahead_left,
        }
        return dataclasses.replace(self, **{k: v for k, v in own.items() if v is not None})
