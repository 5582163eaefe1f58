"""Adaptive CoMC: the plan from loop estimates, re-planned as demand changes, run only where it pays."""

from comc_sim.controllers.adaptive.controller import AdaptiveCoMCController

__all__ = ["AdaptiveCoMCController"]
