"""Constraint b at run time: how soon after the last cooperation the next may begin (pure).

Constraint b (Section II-B) asks that a new cycle begin only once the shockwave of the last has
dissipated, I >= T_sw, and the planner meets it through d <= n omega / lambda - d' (eq. 29), with
I = n / lambda the *expected* cycle (eq. 21). Three readings (``[comc] shockwave_gap``):

- ``strict``: every F passes SC at least T_sw after the previous F did;
- ``paper``: cycles are T_sw apart on average, as I = n / lambda is: time a cycle runs longer than
  T_sw is banked (up to one T_sw) and lets a later one begin that much sooner;
- ``off``: the count alone triggers a cycle (Step 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

BANK_CYCLES = 1.0
"""The "paper" reading banks at most this many T_sw of surplus: over any stretch of the run, the
releases are never more than one more than T_sw spacing allows."""


@dataclass
class ShockwaveSpacing:
    """The spacing rule between consecutive releases (F's passages of SC)."""

    policy: str
    t_sw_s: float
    last_release_s: float = -math.inf
    bank_s: float = 0.0
    """Surplus of earlier intervals over T_sw ("paper"), at most ``BANK_CYCLES`` T_sw."""

    def earliest_s(self) -> float:
        """The earliest time the next F may pass SC."""
        if self.policy == "off" or math.isinf(self.last_release_s):
            return -math.inf
        if self.policy == "paper":
            return self.last_release_s + self.t_sw_s - self.bank_s
        return self.last_release_s + self.t_sw_s

    def released(self, t_sc_s: float) -> None:
        """F passed SC at ``t_sc_s`` (a release or a call-off: either began a shockwave)."""
        if math.isfinite(self.last_release_s):
            surplus = (t_sc_s - self.last_release_s) - self.t_sw_s
            self.bank_s = min(max(self.bank_s + surplus, 0.0), BANK_CYCLES * self.t_sw_s)
        self.last_release_s = t_sc_s
