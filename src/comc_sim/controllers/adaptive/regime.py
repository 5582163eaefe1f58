"""The plan's input flows: hold them while the demand holds, move them when it has changed.

One :class:`Regime` per stream. A change is detected when the plan-window estimate lies beyond the
hysteresis band around the input (both a relative band and a number of standard errors); the change
is placed where a split of the recent counts into two Poisson rates is most likely (the largest
likelihood ratio against one rate), and from then on the input is estimated from the data
since the change, a window that grows up to ``regime_window_s``. Within a regime the input follows
that estimate only when it leaves the relative band. Pure (no facade), tested by hand.
"""

from __future__ import annotations

import math

from comc_sim.controllers.adaptive.estimator import Estimate, Interval, LoopEstimator, latest
from comc_sim.corridor.adaptive_spec import AdaptiveSpec


def outside_band(estimate: Estimate, input_vph: float, rel_band: float, se_band: float) -> bool:
    """Whether an estimate lies beyond both the relative and the standard-error band around the input."""
    gap = abs(estimate.flow_vph - input_vph)
    return gap > rel_band * input_vph and gap > se_band * estimate.se_vph


def _xlogx_rate(count: int, length_s: float) -> float:
    """The term n log(n / T) of one segment's Poisson log-likelihood (the rest cancels in the ratio)."""
    return count * math.log(count / length_s) if count > 0 else 0.0


def change_window_s(intervals: list[Interval], longest_s: float) -> float:
    """Time since the most likely change of rate within the last ``longest_s`` (s).

    The split of the intervals into an older and a newer segment, each at its own Poisson rate, with
    the largest likelihood ratio against one rate for both; ``longest_s`` without a split.
    """
    used, covered = latest(intervals, longest_s)
    total = sum(i.count for i in used)
    best_s, best_gain = covered, 0.0
    newer_n, newer_s = 0, 0.0
    for interval in used[:-1]:
        newer_n += interval.count
        newer_s += interval.length_s
        gain = (
            _xlogx_rate(newer_n, newer_s)
            + _xlogx_rate(total - newer_n, covered - newer_s)
            - _xlogx_rate(total, covered)
        )
        if gain > best_gain + 1e-12:
            best_s, best_gain = newer_s, gain
    return best_s


class Regime:
    """The plan's input flow of one stream and the time its present demand regime began."""

    def __init__(self, spec: AdaptiveSpec) -> None:
        """``spec``: windows and bands."""
        self.spec = spec
        self.input_vph: float | None = None
        self.start_s = -math.inf
        """Data from this time on belong to the present regime."""

    def proposal(self, loop: LoopEstimator, now_s: float) -> float | None:
        """A new input flow (veh/h) for the plan, or None to keep it (None also without data).

        The first estimate is taken as it comes; after a detected change the input waits until the
        new regime's data cover ``plan_window_s``, then follows their estimate (a window that grows
        to ``regime_window_s``) whenever it leaves the relative band.
        """
        spec = self.spec
        recent = loop.estimate(spec.plan_window_s)
        if recent is None:
            return None
        if self.input_vph is None:
            return recent.flow_vph
        if outside_band(recent, self.input_vph, spec.replan_rel_band, spec.replan_se_band):
            self.start_s = now_s - change_window_s(loop.intervals, spec.regime_window_s)
        since_s = now_s - self.start_s
        if since_s < spec.plan_window_s - 1e-9:
            return None  # a change detected: wait for a plan window of the new regime's data
        est = loop.estimate(min(since_s, spec.regime_window_s))
        if est is None or abs(est.flow_vph - self.input_vph) <= spec.replan_rel_band * self.input_vph:
            return None
        return est.flow_vph

    def restart(self, flow_vph: float, now_s: float) -> None:
        """Take ``flow_vph`` as the input of a regime that began a plan window ago (CoMC switching on).

        A switch-on says the demand has changed; the input held from before it may be far off.
        """
        self.input_vph = flow_vph
        self.start_s = now_s - self.spec.plan_window_s
