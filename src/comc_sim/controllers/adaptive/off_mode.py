"""What merges while adaptive CoMC is off: a per-vehicle strategy (``[adaptive] off_mode``).

The strategy (:mod:`comc_sim.controllers.pervehicle`) takes vehicles into its sequence only while
CoMC is off (not while it runs or hands back) and never a vehicle CoMC holds. Switching CoMC on, it
stops taking vehicles and drives those it has to their merge; CoMC appoints no facilitator before
the strategy is done with them, so that a platoon never meets one of its vehicles. Switching off,
CoMC finishes its cycles and hands back its queue first; from then on the strategy takes every
vehicle between its control points and MP, the handed-back ones included.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pandas as pd

from comc_sim.controllers.base import Facade

if TYPE_CHECKING:
    from comc_sim.controllers.comc import CoMCController
    from comc_sim.controllers.pervehicle.sequence import SequenceController


class OffMode:
    """A per-vehicle strategy beside adaptive CoMC, merging while CoMC is off."""

    def __init__(self, strategy: SequenceController) -> None:
        """``strategy``: the off mode's controller (its own settings)."""
        self.strategy = strategy
        self.waits = 0
        """Decision steps in which CoMC would have appointed but waited for the strategy to finish."""

    def start(self, sim: Facade) -> None:
        """The strategy's own checks."""
        self.strategy.start(sim)

    def step(self, sim: Facade, comc: CoMCController | None, off: bool) -> None:
        """One step of the strategy: taking vehicles only while ``off``, never one ``comc`` holds."""
        self.strategy.accepting = off
        self.strategy.excluded = (lambda veh: False) if comc is None else comc.owns
        self.strategy.step(sim)

    def gate(self, comc: CoMCController) -> bool:
        """Whether CoMC may appoint now; False while the strategy still drives vehicles to their merge."""
        if self.strategy.idle:
            return comc.appointing
        self.waits += comc.appointing
        return False

    def summary(self) -> dict[str, object]:
        """The strategy's figures (its ``controller`` key left out) and the waits."""
        own = {k: v for k, v in self.strategy.summary().items() if k != "controller"}
        return {**own, "off_mode": self.strategy.name, "off_mode_waits": self.waits}

    def tables(self) -> dict[str, pd.DataFrame]:
        """The strategy's tables (its merging sequence)."""
        return self.strategy.tables()
