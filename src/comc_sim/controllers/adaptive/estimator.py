"""Traffic-state estimation from induction-loop interval counts: rolling flows with their uncertainty.

Pure functions and a small accumulator, no facade: each loop interval gives a count and a mean speed;
an estimate over a window is the flow q = N / T (veh/h) of the last intervals covering at most the
window, with its Poisson standard error sqrt(N) / T (the counts of a stationary Poisson stream), and
the count-weighted mean speed. Tested against hand-computed values.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from dataclasses import dataclass

from comc_sim.planner.inputs import SECONDS_PER_HOUR


@dataclass(frozen=True)
class Estimate:
    """A flow estimate over a window: flow and its standard error (veh/h), mean speed, time covered."""

    flow_vph: float
    se_vph: float
    """Poisson standard error, sqrt(max(N, 1)) / T: an empty window is not taken as certainly empty."""
    speed_mps: float
    """Count-weighted mean of the intervals' mean speeds (NaN when nobody passed)."""
    covered_s: float
    """Time the estimate covers (the window, or less early in the run)."""

    def shifted(self, z: float) -> float:
        """The flow ``z`` standard errors above the estimate (below for negative ``z``), not below 0."""
        return max(0.0, self.flow_vph + z * self.se_vph)


@dataclass(frozen=True)
class Interval:
    """One completed loop interval: its end (s), its length (s), the vehicles counted, their mean speed."""

    end_s: float
    length_s: float
    count: int
    speed_mps: float


def lanes_total(lanes: list[Interval]) -> Interval:
    """One interval of all lanes' loops: the vehicles added up, their speeds weighted by the counts."""
    count = sum(i.count for i in lanes)
    timed = [(i.count, i.speed_mps) for i in lanes if i.count > 0 and math.isfinite(i.speed_mps)]
    weight = sum(c for c, _ in timed)
    speed = sum(c * v for c, v in timed) / weight if weight else math.nan
    return Interval(lanes[0].end_s, lanes[0].length_s, count, speed)


def latest(intervals: list[Interval], window_s: float) -> tuple[list[Interval], float]:
    """The last intervals that fit into ``window_s``, newest first, and the time they cover (s)."""
    used: list[Interval] = []
    covered = 0.0
    for interval in reversed(intervals):
        if covered + interval.length_s > window_s + 1e-9:
            break
        used.append(interval)
        covered += interval.length_s
    return used, covered


MIN_DISPERSION_INTERVALS = 10
"""Fewest intervals the dispersion of the counts is estimated from (fewer: taken as Poisson, 1)."""


def dispersion(intervals: list[Interval]) -> float:
    """Index of dispersion (variance over mean) of the interval counts, at least 1 (Poisson).

    From successive differences, var = mean((c_i - c_{i-1})^2) / 2, so that a step of the demand
    within the history does not count as noise. The mainline's inserted stream is over-dispersed
    against Poisson (docs/adaptive.md); a standard error from Poisson alone is then too small.
    """
    counts = [i.count for i in intervals]
    if len(counts) < MIN_DISPERSION_INTERVALS or sum(counts) == 0:
        return 1.0
    diffs = [(b - a) ** 2 for a, b in itertools.pairwise(counts)]
    var = sum(diffs) / len(diffs) / 2
    return max(1.0, var / (sum(counts) / len(counts)))


def estimate(intervals: list[Interval], window_s: float, dispersion: float = 1.0) -> Estimate | None:
    """Flow, standard error and mean speed over the last intervals that fit into ``window_s``.

    The standard error is Poisson's times sqrt(``dispersion``). None without a completed interval.
    """
    used, covered = latest(intervals, window_s)
    if not used:
        return None
    count = sum(i.count for i in used)
    flow = count / covered * SECONDS_PER_HOUR
    se = math.sqrt(max(count, 1) * dispersion) / covered * SECONDS_PER_HOUR
    timed = [(i.count, i.speed_mps) for i in used if i.count > 0 and math.isfinite(i.speed_mps)]
    weight = sum(c for c, _ in timed)
    speed = sum(c * v for c, v in timed) / weight if weight else math.nan
    return Estimate(flow, se, speed, covered)


class LoopEstimator:
    """The interval history of one loop (as long as the longest window), and estimates over it."""

    def __init__(self, history_s: float) -> None:
        """``history_s``: the longest window any estimate will ask for."""
        self.history_s = history_s
        self._intervals: deque[Interval] = deque()

    def add(self, interval: Interval) -> None:
        """Record a completed interval, forgetting those beyond the history."""
        self._intervals.append(interval)
        while self._intervals and self._intervals[-1].end_s - self._intervals[0].end_s >= self.history_s:
            self._intervals.popleft()

    @property
    def intervals(self) -> list[Interval]:
        """The recorded intervals, oldest first."""
        return list(self._intervals)

    def estimate(self, window_s: float, overdispersed: bool = False) -> Estimate | None:
        """:func:`estimate` over the recorded intervals.

        With ``overdispersed``, the standard error is scaled by the counts' :func:`dispersion`.
        """
        intervals = list(self._intervals)
        return estimate(intervals, window_s, dispersion(intervals) if overdispersed else 1.0)
