"""Upper-level controllers, looked up by name for ``comc run --controller NAME``."""

from __future__ import annotations

from collections.abc import Callable

from comc_sim.controllers.base import BaseController, Controller, Facade
from comc_sim.simscenario import SimScenario

ControllerFactory = Callable[[SimScenario], Controller]
"""Builds a controller for a scenario."""


def _base(scenario: SimScenario) -> Controller:
    """The do-nothing base case."""
    return BaseController()


CONTROLLERS: dict[str, ControllerFactory] = {"base": _base}
"""Registered controllers by name."""

__all__ = ["CONTROLLERS", "BaseController", "Controller", "ControllerFactory", "Facade"]
