"""The ramp's service: when adaptive CoMC hands the ramp over because its cycles no longer serve it.

A queue that has reached the ramp's entry keeps new arrivals off the ramp. A detector upstream of
that spill-back counts them as they wait (the loop read of :mod:`.controller`). Once a whole platoon's
worth (n of the running plan) or more waits there, the cycles serve less than the demand: a cycle
lost to a call-off or a small gap is never made up, since the plan's cycles are T_sw apart (constraint
b binds) and serve lambda exactly. CoMC is switched off at once (its cycles finish, its queue is
handed back) and stays off until nobody waits to enter (docs/adaptive.md).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class RampService:
    """The hand-over rule and its record (``[adaptive] service_backlog_platoons``)."""

    backlog_platoons: float
    """Platoons of the running plan waiting to enter that hand the ramp over (0: never)."""
    switch_offs: int = 0
    """Hand-overs so far."""
    hold: bool = False
    """CoMC may not switch on: vehicles have waited to enter since the last hand-over."""

    def hands_over(self, waiting: int, n: int) -> bool:
        """Whether ``waiting`` at the ramp's entry hand over a plan of platoons of ``n`` (then counted)."""
        if not self.backlog_platoons or waiting < self.backlog_platoons * n:
            return False
        self.switch_offs += 1
        self.hold = True
        return True

    def read(self, waiting: int) -> None:
        """The latest count at the entry: the hold ends once nobody waits."""
        if waiting == 0:
            self.hold = False
