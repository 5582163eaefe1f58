"""Coordinative Merging Control as a package, one module per step of Section II-A.

``state`` (members, cycles, phases), ``queue`` (steps 1-2 on the ramp), ``facilitator`` (steps 2-3
on the mainline), ``release`` (step 4: pure functions), ``platoon`` and ``merge`` (step 5),
``guards`` (the gap rules, pure), ``results`` (tables and summary) and ``controller`` (the step).
"""

from comc_sim.controllers.comc.controller import CoMCController

__all__ = ["CoMCController"]
