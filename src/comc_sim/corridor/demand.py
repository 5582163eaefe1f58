"""Poisson demand (exponential headways) and the SUMO route file that carries it.

One seed in: the mainline and ramp arrival streams come from ``SeedSequence(seed).spawn(2)``, so
changing one stream's flow leaves the other's arrival times unchanged. A stream with a profile
(``[demand] main_profile``) draws its pieces in turn (:mod:`comc_sim.corridor.demand_profile`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from comc_sim.corridor.demand_profile import piecewise_times_s
from comc_sim.corridor.drivers import W99Spec
from comc_sim.corridor.network import CorridorGeometry
from comc_sim.corridor.scenario import RunScenario
from comc_sim.planner.inputs import SECONDS_PER_HOUR

STREAMS = ("main", "ramp")
"""The two traffic streams; also the vType and route ids."""

DEPART_DECIMALS = 2
"""Depart times are written to 0.01 s."""


HDV_SUFFIX = "_hdv"
"""vType id of a stream's human-driven vehicles: the stream's id plus this."""


@dataclass(frozen=True)
class Arrival:
    """One demanded vehicle: id, stream, desired depart time (s), whether it is a CAV, its entry lane."""

    veh_id: str
    stream: str
    depart_s: float
    cav: bool = True
    lane: int = 0
    """SUMO lane index it enters on (0 the rightmost; a ramp vehicle's is 0)."""

    @property
    def vtype(self) -> str:
        """Its vType id: the stream's (a CAV) or the stream's human one."""
        return self.stream if self.cav else self.stream + HDV_SUFFIX


def stream_of(veh_id: str) -> str:
    """Stream of a vehicle from its id (``main.12`` -> ``main``)."""
    return veh_id.split(".", 1)[0]


def poisson_times_s(flow_vph: float, duration_s: float, rng: np.random.Generator) -> npt.NDArray[np.float64]:
    """Arrival times in [0, duration_s) of a Poisson process with rate ``flow_vph``."""
    if flow_vph <= 0:
        return np.empty(0)
    rate_per_s = flow_vph / SECONDS_PER_HOUR
    expected = rate_per_s * duration_s
    draws = int(expected + 10.0 * np.sqrt(expected) + 50)
    times = np.cumsum(rng.exponential(1.0 / rate_per_s, size=draws))
    while times[-1] < duration_s:
        more = times[-1] + np.cumsum(rng.exponential(1.0 / rate_per_s, size=draws))
        times = np.concatenate([times, more])
    times = np.round(times[times < duration_s], DEPART_DECIMALS)
    return np.asarray(times, dtype=np.float64)


def arrivals(scenario: RunScenario, seed: int) -> list[Arrival]:
    """All demanded vehicles of a run, sorted by depart time (ties: mainline first)."""
    # The first two children drive the arrival times (as before mixed traffic existed); the next
    # two, who is a CAV, so the same seed gives the same arrivals at every CAV share; the fifth, the
    # mainline vehicles' lanes (drawn on a multi-lane freeway only).
    main_ss, ramp_ss, main_kind_ss, ramp_kind_ss, lane_ss = np.random.SeedSequence(seed).spawn(5)
    duration_s = scenario.run.duration_s
    share = scenario.demand.cav_share
    out: list[Arrival] = []
    d = scenario.demand
    for stream, ss, kind_ss, flow, profile in (
        ("main", main_ss, main_kind_ss, d.main_vph, d.main_profile),
        ("ramp", ramp_ss, ramp_kind_ss, d.ramp_vph, d.ramp_profile),
    ):
        rng = np.random.default_rng(ss)
        if profile:  # pieces drawn in turn from the stream's generator (docs/adaptive.md)
            times = piecewise_times_s(profile, duration_s, rng, poisson_times_s)
        else:
            times = poisson_times_s(flow, duration_s, rng)
        cav = np.random.default_rng(kind_ss).random(len(times)) < share
        lanes = np.zeros(len(times), dtype=np.int64)
        if stream == "main" and scenario.network.multilane:
            shares = scenario.demand.lane_shares(scenario.network.main_lanes)
            lanes = np.random.default_rng(lane_ss).choice(len(shares), size=len(times), p=shares)
        out.extend(
            Arrival(f"{stream}.{i}", stream, float(t), bool(c), int(k))
            for i, (t, c, k) in enumerate(zip(times, cav, lanes, strict=True))
        )
    out.sort(key=lambda a: (a.depart_s, a.stream != "main", int(a.veh_id.split(".")[1])))
    return out


def _vtype(vtype_id: str, cc0_m: float, cc1_s: float, scenario: RunScenario, w: W99Spec, stream: str) -> str:
    """A W99 vType of ``stream`` with LC2013: ``w``'s car following, the scenario's lane changing for it."""
    lc = scenario.lane_change.for_stream(stream)
    attrs: dict[str, object] = {
        "id": vtype_id,
        "vClass": "passenger",
        "carFollowModel": "W99",
        "length": scenario.vehicle.length_m,
        "minGap": cc0_m,
        "cc1": cc1_s,
        "cc2": w.cc2_m,
        "cc3": w.cc3_s,
        "cc4": w.cc4_mps,
        "cc5": w.cc5_mps,
        "cc6": w.cc6,
        "cc7": w.cc7_mps2,
        "cc8": w.cc8_mps2,
        "cc9": w.cc9_mps2,
        "accel": w.cc8_mps2,
        "decel": w.decel_mps2,
        "emergencyDecel": w.emergency_decel_mps2,
        "speedFactor": w.speed_factor,
        "speedDev": w.speed_dev,
        "emissionClass": scenario.sumo.emission_class,
        "laneChangeModel": "LC2013",
        "lcStrategic": lc.lc_strategic,
        "lcCooperative": lc.lc_cooperative,
        "lcSpeedGain": lc.lc_speed_gain,
        "lcKeepRight": lc.lc_keep_right,
        "lcAssertive": lc.lc_assertive,
    }
    optional = {
        "lcCooperativeSpeed": lc.lc_cooperative_speed,
        "lcCooperativeHelpTime": lc.lc_cooperative_help_time_s,
        "lcSigma": lc.lc_sigma,
        "lcLookaheadLeft": lc.lc_lookahead_left,
        "lcCooperativeMinSpeed": lc.lc_cooperative_min_speed,
        "lcCooperativeHelpThreshold": lc.lc_cooperative_help_threshold_mps,
    }  # written only when a profile sets them, so SUMO's defaults stay SUMO's
    attrs.update({k: value for k, value in optional.items() if value is not None})
    body = " ".join(f'{k}="{val}"' for k, val in attrs.items())
    return f"    <vType {body}/>"


def vtype_xml(scenario: RunScenario, stream: str) -> str:
    """The CAVs' W99 vType of ``stream`` (the streams share all but the mainline's own ``main_lc_*`` keys)."""
    v = scenario.vehicle
    return _vtype(stream, v.cc0_m, v.cc1_s, scenario, scenario.w99, stream)


def hdv_vtype_xml(scenario: RunScenario, stream: str) -> str:
    """The human-driven vType of ``stream``: W99 with ``[hdv]``'s parameters, the scenario's lane changing."""
    h = scenario.hdv
    return _vtype(stream + HDV_SUFFIX, h.cc0_m, h.cc1_s, scenario, h, stream)


def routes_xml(scenario: RunScenario, geometry: CorridorGeometry, demand: list[Arrival]) -> str:
    """The SUMO route file: the vTypes, two routes, one vehicle per arrival."""
    lines = ["<routes>"]
    lines.extend(vtype_xml(scenario, s) for s in STREAMS)
    if not all(a.cav for a in demand):
        lines.extend(hdv_vtype_xml(scenario, s) for s in STREAMS)
    for stream in STREAMS:
        lines.append(f'    <route id="{stream}" edges="{" ".join(geometry.route(stream))}"/>')
    speed = scenario.demand.depart_speed
    for a in demand:
        lines.append(
            f'    <vehicle id="{a.veh_id}" type="{a.vtype}" route="{a.stream}" '
            f'depart="{a.depart_s:.{DEPART_DECIMALS}f}" departLane="{a.lane}" departPos="base" '
            f'departSpeed="{speed}"/>'
        )
    lines.append("</routes>")
    return "\n".join(lines) + "\n"


def write_routes(scenario: RunScenario, geometry: CorridorGeometry, seed: int, path: Path) -> list[Arrival]:
    """Write the route file of a run; return its arrivals."""
    demand = arrivals(scenario, seed)
    path.write_text(routes_xml(scenario, geometry, demand))
    return demand
