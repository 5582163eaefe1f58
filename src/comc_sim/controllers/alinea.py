"""ALINEA local ramp metering (Papageorgiou, Hadj-Salem & Blosseville 1991), for comparison with CoMC.

A traffic light at the ramp's stop line (``[alinea] stop_line_m`` upstream of MP) is green for
``cycle * r / saturation`` seconds at the start of every cycle, then amber for ``amber_s`` (so a
vehicle too close to stop at b clears the line), red for the rest. At the end of each
cycle the regulator reads the occupancy o(k) of a loop on the through lane downstream of MP and
sets r_A(k) = r_A(k-1) + K_R (o* - o(k)): ALINEA integrates its own rate, not the one the meter
ran. The queue management (Smaragdis & Papageorgiou 2003) asks for r_Q(k) = (w(k) - w_max) / T +
d(k-1), the rate that brings the queue w to its storage w_max in one cycle given the ramp demand d
of the last one; the meter runs at r(k) = max(r_A, r_Q), bounded to [min_rate, max_rate]. (Integrating
the applied r(k-1) instead carried a queue burst of 1320 veh/h on for 6 cycles at o = o*.)
The rules are pure functions (:func:`alinea_rate`, :func:`queue_rate_vph`, :func:`metering_rate`),
tested against hand-computed values.

The meter's queue is CoMC's (:class:`~comc_sim.controllers.comc.queue.RampQueue`): every ramp
vehicle gets a SUMO stop of its own at its queue place behind the stop line, so no vehicle ever
closes in on a standing queue by W99 alone (SUMO's W99 sets no deceleration inside CC0 + CC1 v of
a standing leader: left to the red light, vehicles ran into the queue, 27 collisions in 60 runs).
At green the meter lets go, one after the other from the head, as many as the cycle's rate
discharges and only those that can clear the stop line before the green ends
(:func:`clears_in_s`); the red light stays, for whoever is caught by it. w(k) is the meter's own
count: vehicles that entered the ramp and were not let go yet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from comc_sim.controllers.base import ControlLoop, Facade, LaneChanges, Signal, SumoNeeds
from comc_sim.controllers.comc.queue import RampQueue, place_spacing_m
from comc_sim.controllers.comc.state import Counters
from comc_sim.corridor.controller_specs import AlineaSpec
from comc_sim.corridor.network import lane_detector_id

LOOP_ID = "alinea_occupancy"
"""The controller's occupancy loop (on a multi-lane freeway, one per lane: ``lane_detector_id``)."""

QUEUED_MPS = 2.0
"""A ramp vehicle slower than this upstream of the stop line counts as queued (m/s)."""


QUEUE_PERIOD_S = 1.0
"""How often the queue moves up (stops moved forward for standing vehicles) and the rate is used (s)."""

LINE_GAP_M = 1.0
"""Queue place 0 is this far before the stop line: where SUMO halts a vehicle at a red light (m)."""

CLEAR_MARGIN_S = 1.0
"""A vehicle is let go only if it clears the stop line this long before the green ends (s): W99
starts a standing vehicle a little later than the kinematic estimate."""

LENGTH_M = 4.37
"""Vehicle length for the queue places (m; the corridor's vTypes)."""

CC0_M = 1.5
"""W99 standstill distance CC0 for the queue places (m; Table III)."""


def clears_in_s(dist_m: float, speed_mps: float, accel_mps2: float, v_max_mps: float) -> float:
    """Time to cover ``dist_m`` from ``speed_mps``, accelerating at ``accel_mps2`` up to ``v_max_mps`` (s)."""
    if dist_m <= 0:
        return 0.0
    v0 = min(speed_mps, v_max_mps)
    to_vmax_m = (v_max_mps**2 - v0**2) / (2 * accel_mps2)
    if dist_m <= to_vmax_m:
        return (math.sqrt(v0**2 + 2 * accel_mps2 * dist_m) - v0) / accel_mps2
    return (v_max_mps - v0) / accel_mps2 + (dist_m - to_vmax_m) / v_max_mps


def discharge_count(green_s: float, spec: AlineaSpec) -> int:
    """Vehicles a green of ``green_s`` lets go: its share of the saturation flow (at least one)."""
    return max(1, math.floor(green_s * spec.saturation_vph / 3600.0 + 0.5))


def alinea_rate(previous_vph: float, occupancy_pct: float, spec: AlineaSpec) -> float:
    """r_A(k) = r_A(k-1) + K_R (o* - o(k)) within [min_rate, max_rate] (veh/h); ``previous_vph``: r_A(k-1)."""
    rate = previous_vph + spec.gain_vph_per_pct * (spec.target_occupancy_pct - occupancy_pct)
    return min(max(rate, spec.min_rate_vph), spec.max_rate_vph)


def queue_rate_vph(queue_veh: int, storage_veh: int, demand_vph: float, cycle_s: float) -> float:
    """r_Q(k) = (w(k) - w_max) / T + d(k-1): the rate that leaves w_max queued after one cycle (veh/h)."""
    return (queue_veh - storage_veh) * 3600.0 / cycle_s + demand_vph


def metering_rate(alinea_vph: float, queue_vph: float, spec: AlineaSpec) -> float:
    """r(k) = max(r_A(k), r_Q(k)), within [min_rate, max_rate] (veh/h)."""
    return min(max(alinea_vph, queue_vph, spec.min_rate_vph), spec.max_rate_vph)


def storage_veh(spec: AlineaSpec, ramp_m: float, spacing_m: float) -> int:
    """w_max: the queue places whose vehicle's rear stays ``queue_reserve_m`` from the ramp entry.

    From place 0, ``LINE_GAP_M`` before the stop line; at least one.
    """
    room_m = spec.storage_m(ramp_m) - LINE_GAP_M - LENGTH_M
    return max(1, math.floor(room_m / spacing_m) + 1)


def occupied_places(tail_m: float, place0_m: float, spacing_m: float) -> int:
    """Queue places from place 0 back to a standing tail at ``tail_m`` (0 without one)."""
    if not math.isfinite(tail_m):
        return 0
    return max(0, math.floor((place0_m - tail_m) / spacing_m + 0.5) + 1)


def green_s(rate_vph: float, spec: AlineaSpec) -> float:
    """Green time of a cycle that discharges ``rate_vph`` at the stop line's saturation flow (s)."""
    return min(max(spec.cycle_s * rate_vph / spec.saturation_vph, spec.min_green_s), spec.cycle_s)


@dataclass
class MeterCycle:
    """One metering cycle: what the regulator read and decided."""

    start_s: float
    occupancy_pct: float
    rate_vph: float
    green_s: float
    override: bool
    """Whether the queue management set the rate (r_Q > r_A)."""
    queue_tail_m: float
    queue_veh: int
    """w(k): vehicles on the ramp not let go yet."""
    demand_vph: float
    """d(k-1): vehicles that entered the ramp over the last cycle, as a flow."""


class AlineaController:
    """ALINEA with queue management, driving a ramp meter through the facade."""

    def __init__(
        self,
        spec: AlineaSpec | None = None,
        decision_period_s: float = 0.1,
        accel_mps2: float = 2.75,
        main_lanes: int = 1,
    ) -> None:
        """``decision_period_s``: how often the signal is set and arrivals get their stop.

        The green is rounded to it; ``accel_mps2``: a ramp vehicle's acceleration from the line (cc8);
        ``main_lanes``: the freeway's lanes, each with a loop at the detector's cross-section.
        """
        self.spec = spec or AlineaSpec()
        self.accel_mps2 = accel_mps2
        self.counters = Counters()
        spacing_m = place_spacing_m(LENGTH_M, CC0_M)
        self.queue = RampQueue(-self.spec.stop_line_m - LINE_GAP_M, spacing_m, self.counters)
        self.storage_veh = 0
        """w_max (set at start, from the ramp's length)."""
        self._arrivals = 0
        """Vehicles that entered the ramp in the current cycle."""
        self._longest_m = 0.0
        """The queue's longest extent from the stop line's side, MP-relative (read every second; m)."""
        self._most_queued = 0
        """The most vehicles the meter held over the run, its own count (read every second)."""
        self._let_go: list[str] = []
        """Vehicles let go this cycle, in order (the last one limits the queue's head)."""
        self.released = 0
        """Vehicles let go over the run."""
        self._next_tidy_s = 0.0
        self._budget = 0
        """How many more vehicles this cycle's green lets go."""
        self.decision_period_s = decision_period_s
        spec_x = self.spec.detector_x_m
        self.needs = SumoNeeds(
            ramp_meter_m=self.spec.stop_line_m,
            loops=tuple(
                ControlLoop(lane_detector_id(LOOP_ID, k, main_lanes), spec_x, self.spec.cycle_s, lane=k)
                for k in range(main_lanes)
            ),
        )
        self.cycles: list[MeterCycle] = []
        self._rate_vph = self.spec.max_rate_vph
        """r(k): the rate the meter runs in the present cycle."""
        self._alinea_vph = self.spec.max_rate_vph
        """r_A(k-1): ALINEA's own rate of the last cycle (its integrator, apart from r_Q)."""
        self._shown: Signal | None = None

    def start(self, sim: Facade) -> None:
        """The first cycle runs at the largest rate (no occupancy measured yet)."""
        self.storage_veh = storage_veh(self.spec, sim.geometry().ramp_m, self.queue.spacing_m)
        self._begin_cycle(sim, sim.time_s(), math.nan, math.nan, self._queued_veh(sim), override=False)

    def step(self, sim: Facade) -> None:
        """At a cycle's end: read the loop, update the rate; within a cycle: green, then red."""
        now = sim.time_s()
        current = self.cycles[-1]
        if now >= current.start_s + self.spec.cycle_s - 1e-9:
            occupancy = self._occupancy_pct(sim)
            by_alinea = alinea_rate(self._alinea_vph, occupancy, self.spec)
            self._alinea_vph = by_alinea
            demand = self._arrivals * 3600.0 / (now - current.start_s)
            queued = self._queued_veh(sim)
            by_queue = queue_rate_vph(queued, self.storage_veh, demand, self.spec.cycle_s)
            self._rate_vph = metering_rate(by_alinea, by_queue, self.spec)
            self._begin_cycle(sim, now, occupancy, demand, queued, override=by_queue > by_alinea)
            current = self.cycles[-1]
        into_s = now - current.start_s
        self._serve_queue(sim, now, current, into_s)
        if into_s < current.green_s - 1e-9:
            self._show(sim, Signal.GREEN)
        elif into_s < current.green_s + self.spec.amber_s - 1e-9:
            self._show(sim, Signal.AMBER)
        else:
            self._show(sim, Signal.RED)

    def _occupancy_pct(self, sim: Facade) -> float:
        """The cross-section's occupancy: the mean over its lanes' loops (one lane: that loop's)."""
        readings = [sim.loop_occupancy_pct(loop.loop_id) for loop in self.needs.loops]
        return sum(readings) / len(readings)

    def _begin_cycle(
        self, sim: Facade, now: float, occupancy: float, demand_vph: float, queued: int, override: bool
    ) -> None:
        rate = self._rate_vph
        tail = self._queue_tail_m(sim)
        self.cycles.append(
            MeterCycle(now, occupancy, rate, green_s(rate, self.spec), override, tail, queued, demand_vph)
        )
        self._arrivals = 0
        self._let_go = [v for v in self._let_go if sim.x_m(v) < -self.spec.stop_line_m]  # not past yet
        self._budget = discharge_count(self.cycles[-1].green_s, self.spec)
        self._show(sim, Signal.GREEN)

    def _serve_queue(self, sim: Facade, now: float, cycle: MeterCycle, into_s: float) -> None:
        """Give arrivals their stop, move the queue up, and at green let the head go."""
        for veh in sim.left():  # SUMO teleported it out of the queue: no longer the meter's to hold
            self.counters.vehicles_lost += self.queue.drop(veh)
        for veh in sim.departed():
            if sim.stream(veh) == "ramp":
                self.queue.register(sim, veh, self._front_limit(sim))
                self._arrivals += 1
        if now >= self._next_tidy_s - 1e-9:
            self._next_tidy_s = now + QUEUE_PERIOD_S
            self.queue.tidy(sim, self._front_limit(sim), frozen=False)
            self._longest_m = max(self._longest_m, -self._queue_tail_m(sim))
            self._most_queued = max(self._most_queued, len(self.queue.vehicles))
        left_s = cycle.green_s - into_s - CLEAR_MARGIN_S
        v_max = sim.geometry().ramp_speed_mps
        while self._budget > 0 and self.queue.vehicles and left_s > 0:
            head = self.queue.vehicles[0]
            dist = -self.spec.stop_line_m - sim.x_m(head)
            if clears_in_s(dist, sim.speed_mps(head), self.accel_mps2, v_max) > left_s:
                break
            self.queue.pop_front(1)
            sim.release(head)
            sim.set_lane_changes(head, LaneChanges.DEFAULT)
            self._let_go.append(head)
            self._budget -= 1
            self.released += 1

    def _front_limit(self, sim: Facade) -> float:
        """How far forward the queue's head may stop: up to place 0.

        Unless the last vehicle let go stands before the stop line (caught by the red light): behind it.
        """
        while self._let_go:
            last = self._let_go[-1]
            x = sim.x_m(last)
            if math.isnan(x) or x >= -self.spec.stop_line_m:
                self._let_go.pop()
                continue
            return x if sim.speed_mps(last) < QUEUED_MPS else math.inf
        return math.inf

    def _show(self, sim: Facade, signal: Signal) -> None:
        if signal != self._shown:
            sim.set_ramp_signal(signal)
            self._shown = signal

    def _queued_veh(self, sim: Facade) -> int:
        """w(k): the meter's count of vehicles not let go, or the places up to the standing tail if more.

        A queue moving up after a green stands spread out for a while (its stops move up one standing
        vehicle at a time): 36 vehicles stood back to 630 m in 2C, where the count alone read 36 of 51
        places, and vehicles could not enter the ramp (insertion delay 12 s on average).
        """
        place0 = self.queue.place_x_m(0)
        spread = occupied_places(self._queue_tail_m(sim), place0, self.queue.spacing_m)
        return max(len(self.queue.vehicles), spread)

    def _queue_tail_m(self, sim: Facade) -> float:
        """Position of the rearmost ramp vehicle standing (slower than 2 m/s) before the stop line.

        m from MP; inf if none. Every vehicle counts, not only those up to the first moving one: in
        a queue of stops, vehicles move up one at a time, and a tail cut at the first of them put the
        queue at 330-360 m in 2C while it stood back to 631 m, 69 m from the ramp entry (recorded,
        ``longest_queue_m``; the queue management counts vehicles, w).
        """
        tail = math.inf
        stop_line = -self.spec.stop_line_m
        for veh in sim.vehicles("ramp"):
            x = sim.x_m(veh)
            if x < stop_line and sim.speed_mps(veh) < QUEUED_MPS:
                tail = min(tail, x)
        return tail

    def tables(self) -> dict[str, pd.DataFrame]:
        """The ``meter`` table: one row per cycle."""
        return {"meter": pd.DataFrame([vars(c) for c in self.cycles])}

    def summary(self) -> dict[str, object]:
        """ALINEA's figures for ``summary.json``."""
        measured = [c for c in self.cycles if math.isfinite(c.occupancy_pct)]
        settled = [c.occupancy_pct for c in measured if c.start_s >= 600.0]
        return {
            "controller": "alinea",
            "meter_cycles": len(self.cycles),
            "mean_occupancy_pct": sum(settled) / len(settled) if settled else math.nan,
            "target_occupancy_pct": self.spec.target_occupancy_pct,
            "mean_rate_vph": sum(c.rate_vph for c in self.cycles) / len(self.cycles)
            if self.cycles
            else math.nan,
            "override_cycles": sum(c.override for c in self.cycles),
            "longest_queue_m": self._longest_m,
            "queue_storage_veh": self.storage_veh,
            "most_queued_veh": self._most_queued,
            "meter_released": self.released,
            "holds_refused": self.counters.holds_refused,
            "vehicles_lost": self.counters.vehicles_lost,
            "queue_overflow": self.counters.queue_overflow,
        }
