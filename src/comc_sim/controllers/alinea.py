"""ALINEA local ramp metering (Papageorgiou, Hadj-Salem & Blosseville 1991), for comparison with CoMC.

A traffic light at the ramp's stop line (``[alinea] stop_line_m`` upstream of MP) is green for
``cycle * r / saturation`` seconds at the start of every cycle, then amber for ``amber_s`` (so a
vehicle too close to stop at b clears the line), red for the rest. At the end of each
cycle the regulator reads the occupancy o(k) of a loop on the through lane downstream of MP and
sets r(k) = r(k-1) + K_R (o* - o(k)), bounded to [min_rate, max_rate]. A queue override flushes
the ramp (r = max_rate) while the queue's tail is within ``queue_override_m`` of the ramp entry.
The regulator is a pure function (:func:`alinea_rate`), tested against hand-computed values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from comc_sim.controller_specs import AlineaSpec
from comc_sim.controllers.base import ControlLoop, Facade, Signal, SumoNeeds

LOOP_ID = "alinea_occupancy"
"""The controller's occupancy loop."""

QUEUED_MPS = 2.0
"""A ramp vehicle slower than this upstream of the stop line counts as queued (m/s)."""


def alinea_rate(previous_vph: float, occupancy_pct: float, spec: AlineaSpec) -> float:
    """r(k) = r(k-1) + K_R (o* - o(k)), within [min_rate, max_rate] (veh/h)."""
    rate = previous_vph + spec.gain_vph_per_pct * (spec.target_occupancy_pct - occupancy_pct)
    return min(max(rate, spec.min_rate_vph), spec.max_rate_vph)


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
    queue_tail_m: float


class AlineaController:
    """ALINEA with a queue override, driving a ramp meter through the facade."""

    def __init__(self, spec: AlineaSpec | None = None, decision_period_s: float = 1.0) -> None:
        """``decision_period_s``: how often the signal is set (the green is rounded to it)."""
        self.spec = spec or AlineaSpec()
        self.decision_period_s = decision_period_s
        self.needs = SumoNeeds(
            ramp_meter_m=self.spec.stop_line_m,
            loops=(ControlLoop(LOOP_ID, self.spec.detector_x_m, self.spec.cycle_s),),
        )
        self.cycles: list[MeterCycle] = []
        self._rate_vph = self.spec.max_rate_vph
        self._shown: Signal | None = None

    def start(self, sim: Facade) -> None:
        """The first cycle runs at the largest rate (no occupancy measured yet)."""
        self._begin_cycle(sim, sim.time_s(), math.nan, override=False, tail_m=math.nan)

    def step(self, sim: Facade) -> None:
        """At a cycle's end: read the loop, update the rate; within a cycle: green, then red."""
        now = sim.time_s()
        current = self.cycles[-1]
        if now >= current.start_s + self.spec.cycle_s - 1e-9:
            occupancy = sim.loop_occupancy_pct(LOOP_ID)
            tail = self._queue_tail_m(sim)
            override = tail < -sim.geometry().ramp_m + self.spec.queue_override_m
            self._rate_vph = alinea_rate(self._rate_vph, occupancy, self.spec)
            self._begin_cycle(sim, now, occupancy, override, tail)
            current = self.cycles[-1]
        into_s = now - current.start_s
        if into_s < current.green_s - 1e-9:
            self._show(sim, Signal.GREEN)
        elif into_s < current.green_s + self.spec.amber_s - 1e-9:
            self._show(sim, Signal.AMBER)
        else:
            self._show(sim, Signal.RED)

    def _begin_cycle(self, sim: Facade, now: float, occupancy: float, override: bool, tail_m: float) -> None:
        rate = self.spec.max_rate_vph if override else self._rate_vph
        self.cycles.append(MeterCycle(now, occupancy, rate, green_s(rate, self.spec), override, tail_m))
        self._show(sim, Signal.GREEN)

    def _show(self, sim: Facade, signal: Signal) -> None:
        if signal != self._shown:
            sim.set_ramp_signal(signal)
            self._shown = signal

    def _queue_tail_m(self, sim: Facade) -> float:
        """Position of the last queued ramp vehicle before the stop line (m from MP; inf if none)."""
        tail = math.inf
        stop_line = -self.spec.stop_line_m
        for veh in sim.vehicles("ramp"):  # downstream-first
            x = sim.x_m(veh)
            if x > stop_line:
                continue
            if sim.speed_mps(veh) >= QUEUED_MPS:
                break  # the queue ends where traffic moves again
            tail = x
        return tail

    def tables(self) -> dict[str, pd.DataFrame]:
        """The ``meter`` table: one row per cycle."""
        return {"meter": pd.DataFrame([vars(c) for c in self.cycles])}

    def summary(self) -> dict[str, object]:
        """ALINEA's figures for ``summary.json``."""
        measured = [c for c in self.cycles if math.isfinite(c.occupancy_pct)]
        settled = [c.occupancy_pct for c in measured if c.start_s >= 600.0]
        tails = [c.queue_tail_m for c in self.cycles if math.isfinite(c.queue_tail_m)]
        return {
            "controller": "alinea",
            "meter_cycles": len(self.cycles),
            "mean_occupancy_pct": sum(settled) / len(settled) if settled else math.nan,
            "target_occupancy_pct": self.spec.target_occupancy_pct,
            "mean_rate_vph": sum(c.rate_vph for c in self.cycles) / len(self.cycles)
            if self.cycles
            else math.nan,
            "override_cycles": sum(c.override for c in self.cycles),
            "longest_queue_m": -min(tails) if tails else 0.0,
        }
