"""Per-vehicle CAV merging strategies to compare CoMC with (docs/strategies.md).

Each ramp vehicle is given a place in one merging sequence, and every vehicle of the sequence is
steered by speed commands on its own: ``fifo-optimal`` (:mod:`.fifo`, after Rios-Torres &
Malikopoulos 2017) and ``virtual-platoon`` (:mod:`.virtual`, virtual-vehicle mapping). Both talk to
the :class:`~comc_sim.controllers.base.Facade` only; the maths is in :mod:`.profile`.
"""

from comc_sim.controllers.pervehicle.fifo import FifoOptimalController
from comc_sim.controllers.pervehicle.virtual import VirtualPlatoonController

__all__ = ["FifoOptimalController", "VirtualPlatoonController"]
