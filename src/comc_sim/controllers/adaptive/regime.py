"""The plan's input flows: hold them while the demand holds, move them when it has changed.

One :class:`Regime` per stream. A change is detected when the plan-window estimate lies beyond the
hysteresis band around the input (both a relative band and a number of standard errors); the change
is placed at the start of the window ending now whose estimate lies the most standard errors from
the input (the shortest clearly new window), and from then on the input is estimated from the data
since the change, a window that grows up to ``regime_window_s``. Within a regime the input follows
that estimate only when it leaves the relative band. Pure (no facade), tested by hand.
"""

from __future__ import annotations

import math

from comc_sim.adaptive_spec import AdaptiveSpec
from comc_sim.controllers.adaptive.estimator import Estimate, LoopEstimator


def outside_band(estimate: Estimate, input_vph: float, rel_band: float, se_band: float) -> bool:
    """Whether an estimate lies beyond both the relative and the standard-error band around the input."""
    gap = abs(estimate.flow_vph - input_vph)
    return gap > rel_band * input_vph and gap > se_band * estimate.se_vph


def change_window_s(loop: LoopEstimator, input_vph: float, longest_s: float, step_s: float) -> float:
    """The window ending now (a multiple of ``step_s``) whose estimate lies the most standard errors off.

    Up to ``longest_s``; "off" is from ``input_vph``.
    """
    best_s, best_z = longest_s, -math.inf
    k = 1
    while k * step_s <= longest_s + 1e-9:
        est = loop.estimate(k * step_s)
        if est is not None and est.covered_s >= k * step_s - 1e-9:
            z = abs(est.flow_vph - input_vph) / est.se_vph
            if z > best_z:
                best_s, best_z = k * step_s, z
        k += 1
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
        """A new input flow (veh/h) for the plan, or None to keep it (None also without data)."""
        spec = self.spec
        recent = loop.estimate(spec.plan_window_s)
        if recent is None:
            return None
        detected = False
        if self.input_vph is not None and outside_band(
            recent, self.input_vph, spec.replan_rel_band, spec.replan_se_band
        ):
            detected = True
            back_s = change_window_s(loop, self.input_vph, spec.plan_window_s, spec.loop_period_s)
            self.start_s = now_s - back_s
        window = min(max(now_s - self.start_s, spec.plan_window_s), spec.regime_window_s)
        est = loop.estimate(window)
        if est is None:
            return None
        if self.input_vph is None or detected:
            return est.flow_vph
        if abs(est.flow_vph - self.input_vph) > spec.replan_rel_band * self.input_vph:
            return est.flow_vph
        return None
